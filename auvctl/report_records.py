"""Typed record of the ``report`` summary (``report.yaml``, :mod:`auvctl.stages.report`).

The summary is a :class:`ReportSummary` written with :meth:`~ReportSummary.to_dict` (keys = field names, in
field order: the bytes the stage wrote before the record) and read with :meth:`~ReportSummary.from_dict`, which
names a missing key. It holds no number but the page's size: what the page is (its file name, sha256 and bytes,
also in the artifact's ``files``), the chapters it has, and which stages have their chapter in it, which lack
their artifacts and which have no chapter. Imports nothing of auvctl but the summary records' base
(:mod:`auvctl.summary_base`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .summary_base import _int, _plain, _pair, _Record, _str

__all__ = ["ReportSummary"]


def _strs(v, where=None):
    return None if v is None else [str(x) for x in v]


@dataclass(frozen=True)
class ReportSummary(_Record):
    """The summary of a ``report`` artifact."""

    _STAGE = "report"

    html: str                           # the page's file name, in the run folder
    html_sha256: str
    html_bytes: int
    sections: list                      # the chapters' keys (auvctl.report.section.Section.key), in page order
    stages_present: list                # stages whose chapter is in the page (auvctl.report.render.stage_status)
    stages_missing: list                # stages with a chapter the spec asks for whose artifacts are not in the folder
    stages_without_section: list        # pipeline stages that have no chapter


_pair(ReportSummary, html=_plain(_str), html_sha256=_plain(_str), html_bytes=_plain(_int), sections=_plain(_strs),
      stages_present=_plain(_strs), stages_missing=_plain(_strs), stages_without_section=_plain(_strs))
