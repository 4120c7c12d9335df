"""Figures drawn in worker processes (auvctl.report.figure_pool): the same page as in one process.

Expected values: the second implementation is the report's own in-process drawing (the
figure functions called outside ``parallel_figures``), compared byte for byte.
"""

import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from auvctl.report import figure_pool, figures
from auvctl.report.figure_pool import PendingFigure, parallel_figures, report_processes
from auvctl.report.render import data_uri
from auvctl.report.variants_figure import case_bars


class _Signal(np.ndarray):
    """An ndarray subclass with an attribute that pickling drops (as python-control's NamedSignal)."""

    def __array_finalize__(self, obj):
        self.labels = getattr(obj, "labels", None)

    def __reduce__(self):  # pickles without its attribute and fails on use, like NamedSignal
        return (np.ndarray.__new__, (np.ndarray, (0,)))


def _calls():
    poles = np.array([-1.0 + 2j, -1.0 - 2j, -0.3, 0.05])
    omega = np.logspace(-2, 2, 60).view(_Signal)
    return [
        lambda: figures.pole_map([("model", poles)], title="poles"),
        lambda: figures.design_bounds(omega, [("S_o bound", 1.0 / (1.0 + 1.0 / omega), 1.0 + 0 * omega)]),
        lambda: case_bars(["a", "b"], ["A"], {"A": [1.0, 2.0]}, {"A": [0.0, 5.0]}),
    ]


def _check_page_equals_the_one_drawn_in_process():
    # reference: the same figure calls drawn in this process (no pool active)
    serial = [data_uri(c()) for c in _calls()]
    with parallel_figures(2) as pool:
        assert pool is not None
        pending = [c() for c in _calls()]
        assert all(isinstance(p, PendingFigure) for p in pending)
        page = "\n".join(f'<img src="{data_uri(p)}">' for p in pending)
        resolved = pool.resolve(page)
    assert resolved == "\n".join(f'<img src="{s}">' for s in serial)


def _check_a_figure_not_in_the_page_is_only_skipped():
    # a figure the page does not show is dropped (as in-process); one shown twice is replaced twice
    with parallel_figures(2) as pool:
        unused = figures.pole_map([("model", [-2.0])], title="unused")
        token = figures.pole_map([("model", [-1.0])], title="t")
        assert pool.resolve("<p>no figure</p>") == "<p>no figure</p>"
        twice = pool.resolve(data_uri(token) + " " + data_uri(token))
        assert twice == data_uri(pool.svg(token)) + " " + data_uri(pool.svg(token))
        assert str(unused) not in twice and "auvctl-pending-figure" not in twice


def _in_a_fresh_process(check):
    """Run ``check`` here, or in a fresh interpreter when other threads run in this one (a test
    before may leave some, e.g. a Dask cluster's), where the pool draws in-process instead."""
    if threading.active_count() == 1:
        check()
        return
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"import test_figure_pool as t; t.{check.__name__}()")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]


def test_page_equals_the_one_drawn_in_process():
    _in_a_fresh_process(_check_page_equals_the_one_drawn_in_process)


def test_a_figure_not_in_the_page_is_only_skipped():
    _in_a_fresh_process(_check_a_figure_not_in_the_page_is_only_skipped)


def test_outside_the_block_figures_draw_in_process():
    # with one process (or none) nothing is deferred: the plain SVG text comes back
    with parallel_figures(1) as pool:
        assert pool is None
        svg = figures.pole_map([("model", [-1.0])], title="t")
    assert svg.lstrip().startswith("<?xml") and not isinstance(svg, PendingFigure)
    assert not figure_pool._ACTIVE


def test_process_count_from_the_environment(monkeypatch):
    monkeypatch.setenv("AUVCTL_REPORT_PROCESSES", "0")
    assert report_processes() == 0
    monkeypatch.setenv("AUVCTL_REPORT_PROCESSES", "64")
    assert report_processes() <= 64
    for bad in ("two", "-1"):
        monkeypatch.setenv("AUVCTL_REPORT_PROCESSES", bad)
        with pytest.raises(ValueError, match=f"AUVCTL_REPORT_PROCESSES must be a whole number >= 0, got '{bad}'"):
            report_processes()
