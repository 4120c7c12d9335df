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

Outside :func:`parallel_figures` (tests, library callers) a figure function draws in the
calling process as before. The number of worker processes is ``AUVCTL_REPORT_PROCESSES``
(default: 2, at most the number of cores; ``0`` or ``1``: draw in the report's own process).
Workers start from a fork server that has imported matplotlib and the figure modules
(``multiprocessing`` context ``forkserver``: no fork of a process that may hold library
threads, no import per worker).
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

__all__ = ["figure", "PendingFigure", "FigurePool", "parallel_figures", "report_processes", "FIGURE_MODULES"]

#: modules whose figure functions the workers import before the first figure (fork server preload)
FIGURE_MODULES = ("auvctl.report.figures", "auvctl.report.sweep_figure", "auvctl.report.variants_figure")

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

    def __init__(self, executor: ProcessPoolExecutor):
        self._executor = executor
        self._nonce = secrets.token_hex(8)
        self._futures: dict[str, Future] = {}

    def submit(self, module: str, name: str, args, kwargs) -> PendingFigure:
        token = PendingFigure(f"auvctl-pending-figure-{self._nonce}-{len(self._futures)}")
        self._futures[str(token)] = self._executor.submit(_draw, module, name, _plain(args), _plain(kwargs))
        return token

    def svg(self, token: str) -> str:
        """The SVG document of ``token`` (waits for it; a worker's exception is raised here)."""
        return self._futures[str(token)].result()

    def resolve(self, html: str) -> str:
        """``html`` with every token replaced by the base64 text of its SVG (as in ``data_uri``).

        Raises RuntimeError when a submitted figure's token is not in ``html`` exactly once (a
        template that used a figure other than through ``data_uri``).
        """
        pattern = re.compile(f"auvctl-pending-figure-{self._nonce}-[0-9]+")
        counts: dict[str, int] = {}

        def put(match):
            key = match.group(0)
            counts[key] = counts.get(key, 0) + 1
            return base64.b64encode(self.svg(key).encode("utf-8")).decode("ascii")

        out = pattern.sub(put, html)
        wrong = [k for k in self._futures if counts.get(k) != 1]
        if wrong:
            raise RuntimeError(f"report figures {wrong} appear {[counts.get(k, 0) for k in wrong]} times in the page "
                               f"(expected once each, through the data_uri filter)")
        return out


@contextlib.contextmanager
def parallel_figures(processes: int | None = None):
    """Within the block, decorated figure functions draw in ``processes`` workers (default
    :func:`report_processes`); yields the :class:`FigurePool`, or None when drawing in-process
    (fewer than 2 processes, or the pool cannot start)."""
    n = report_processes() if processes is None else processes
    if n < 2:
        yield None
        return
    import multiprocessing
    try:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(FIGURE_MODULES))
        executor = ProcessPoolExecutor(max_workers=n, mp_context=ctx)
    except (OSError, ValueError):  # pragma: no cover - no forkserver on this platform: draw in-process
        yield None
        return
    pool = FigurePool(executor)
    _ACTIVE.append(pool)
    try:
        yield pool
    finally:
        _ACTIVE.remove(pool)
        executor.shutdown(wait=True, cancel_futures=True)
