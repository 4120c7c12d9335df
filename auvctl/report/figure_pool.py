"""Drawing the report's figures in worker processes while its chapters are assembled.

Every figure function of the report (``auvctl.report.figures`` and the chapter figure
modules) is a pure function of plain data that returns an SVG document, and matplotlib's
drawing (text layout, ticks, constrained layout) is most of the report's time. Inside
:func:`parallel_figures`, a figure function decorated with :func:`figure` does not draw:
it sends its arguments to a process pool and returns a :class:`PendingFigure`, a token
that the templates embed through :func:`auvctl.report.render.data_uri` like an SVG
document; :meth:`FigurePool.resolve` then puts each finished SVG (base64, as
``data_uri`` does) in place of its token. The page is byte-for-byte the one drawn in one
process (the figures are deterministic: fixed SVG id salt, no date; a test compares).
A template must embed a figure through ``data_uri`` only (every template does, through the
``figure`` macro); the figure's text itself is not available before the page is done.

Outside :func:`parallel_figures` (tests, library callers) a figure function draws in the
calling process as before. The number of worker processes is ``AUVCTL_REPORT_PROCESSES``
(default: 2, at most the number of cores; ``0`` or ``1``: draw in the report's own process).
Workers are forked from the report's process (``multiprocessing`` context ``fork``, as the
campaign's process pool): they start at once with matplotlib and the figure modules already
imported, and they do not import the caller's main script again, which ``forkserver`` and
``spawn`` do (a library caller's script without an ``if __name__ == "__main__"`` guard would
start the report again in every worker). A process with other threads running is not forked
(a lock held by one of them would stay locked in the child): its figures draw in-process, as
on a platform without ``fork``.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import importlib
import os
import re
import secrets
from concurrent.futures import Future, ProcessPoolExecutor

__all__ = ["figure", "PendingFigure", "FigurePool", "parallel_figures", "report_processes"]

_ACTIVE: list = []  # the FigurePool of the innermost parallel_figures() block of this process


class PendingFigure(str):
    """A figure being drawn in a worker: its text is a token that :meth:`FigurePool.resolve` replaces."""

    __slots__ = ()


def figure(fn):
    """Decorator of a figure function (``fn(...) -> SVG text``): deferred to the active pool, if any.

    The undecorated function is ``wrapper.draw`` (what a worker calls).
    """
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if _ACTIVE:
            return _ACTIVE[-1].submit(fn.__module__, fn.__name__, args, kwargs)
        return fn(*args, **kwargs)
    wrapper.draw = fn
    return wrapper


def _plain(value):
    """``value`` with every numpy array subclass (python-control's NamedSignal, whose attributes do
    not survive pickling) as a plain ndarray, through lists, tuples and dicts: the same numbers."""
    import numpy as np
    if isinstance(value, np.ndarray):
        return value if type(value) is np.ndarray else np.asarray(value)
    if type(value) in (list, tuple):  # not a named tuple: its type is kept
        items = [_plain(v) for v in value]
        return items if type(value) is list else tuple(items)
    if type(value) is dict:
        return {k: _plain(v) for k, v in value.items()}
    return value


def _draw(module: str, name: str, args, kwargs) -> str:
    """Worker side: the SVG of ``module.name(*args, **kwargs)``."""
    return getattr(importlib.import_module(module), name).draw(*args, **kwargs)


def report_processes() -> int:
    """Worker processes for the figures from ``AUVCTL_REPORT_PROCESSES`` (default 2, capped at the cores)."""
    text = os.environ.get("AUVCTL_REPORT_PROCESSES", "2").strip()
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"AUVCTL_REPORT_PROCESSES must be a whole number >= 0, got {text!r}") from None
    if n < 0:
        raise ValueError(f"AUVCTL_REPORT_PROCESSES must be a whole number >= 0, got {text!r}")
    return min(n, os.cpu_count() or 1)


class FigurePool:
    """Figures submitted to a process pool; tokens replaced by their SVG in the finished page."""

    def __init__(self, executor: ProcessPoolExecutor, processes: int):
        self._executor = executor
        self.processes = processes
        self._nonce = secrets.token_hex(8)
        self._futures: dict[str, Future] = {}

    def submit(self, module: str, name: str, args, kwargs) -> PendingFigure:
        token = PendingFigure(f"auvctl-pending-figure-{self._nonce}-{len(self._futures)}")
        self._futures[str(token)] = self._executor.submit(_draw, module, name, _plain(args), _plain(kwargs))
        return token

    @property
    def count(self) -> int:
        """Figures submitted so far."""
        return len(self._futures)

    def svg(self, token: str) -> str:
        """The SVG document of ``token`` (waits for it; a worker's exception is raised here)."""
        return self._futures[str(token)].result()

    def resolve(self, html: str) -> str:
        """``html`` with every token replaced by the base64 text of its SVG (as ``data_uri`` writes it).

        A figure whose token is not in the page (a chapter that computed a figure its template
        does not show) is only wasted work, as in-process; every token in the page is replaced.
        """
        pattern = re.compile(f"auvctl-pending-figure-{self._nonce}-[0-9]+")
        return pattern.sub(lambda m: base64.b64encode(self.svg(m.group(0)).encode("utf-8")).decode("ascii"), html)


@contextlib.contextmanager
def parallel_figures(processes: int | None = None):
    """Within the block, decorated figure functions draw in ``processes`` workers (default
    :func:`report_processes`); yields the :class:`FigurePool`, or None when drawing in-process
    (fewer than 2 processes, no ``fork`` on this platform, or other threads running)."""
    n = report_processes() if processes is None else processes
    if n < 2:
        yield None
        return
    import multiprocessing
    import threading
    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
        yield None  # no fork, or not safely: draw in-process
        return
    executor = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"))
    pool = FigurePool(executor, n)
    _ACTIVE.append(pool)
    try:
        yield pool
    finally:
        _ACTIVE.remove(pool)
        executor.shutdown(wait=True, cancel_futures=True)
