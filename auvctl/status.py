"""What ``auvctl run`` would do, and why, without running anything (``auvctl status``).

For every stage, in pipeline order: up to date, would run (with the reason of
:func:`auvctl.pipeline.why_stale`, down to the changed keys with their old and
new values), or not asked for by the spec. A stage whose own inputs are
unchanged still runs when a parent it reads would be remade first (its manifest
hash then changes), so the plan propagates down the pipeline. The Monte Carlo
campaign is listed last: ``auvctl campaign`` runs it, not ``auvctl run``; after it the
design sweep when the spec has one (``auvctl sweep``).

Reads manifests only (no lock, no numerical import).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .keydiff import Change
from .pipeline import CAMPAIGN, SWEEP, stage_order, stale_changes

__all__ = ["StageStatus", "UP_TO_DATE", "WOULD_RUN", "NOT_ASKED", "pipeline_status"]

UP_TO_DATE = "up to date"
WOULD_RUN = "would run"
NOT_ASKED = "not in the spec"


@dataclass(frozen=True)
class StageStatus:
    """One stage's status: name, state, reason, the key-level changes behind it, the command that runs it."""

    stage: str
    state: str
    reason: str | None
    changes: tuple[Change, ...] = field(default=())
    command: str = "auvctl run"

    def plain(self) -> dict:
        """JSON form."""
        return {"stage": self.stage, "state": self.state, "reason": self.reason,
                "changes": [c.plain() for c in self.changes], "command": self.command}


def pipeline_status(study, out_dir, *, force: bool = False) -> list[StageStatus]:
    """The status of every stage of ``auvctl run`` on ``study`` in ``out_dir``, then of the campaign.

    Parameters
    ----------
    study : auvctl.spec.Study
    out_dir : path
        The run folder (need not exist).
    force : bool
        As ``auvctl run --force``: every stage the spec asks for would run.
    """
    out_dir = Path(out_dir)
    rows, remade = [], set()
    for st in stage_order():
        if not st.active(study):
            rows.append(StageStatus(st.name, NOT_ASKED, f"no {st.only_with_section} section in the spec"))
            continue
        reason, found = ("forced (--force)", []) if force else stale_changes(st, study, out_dir)
        if reason is None:
            parent = next((p for p in st.parents + st.optional_parents if p in remade), None)
            if parent is not None:
                reason = f"parent artifact '{parent}' would be remade first"
        if reason is None:
            rows.append(StageStatus(st.name, UP_TO_DATE, None))
        else:
            remade.add(st.name)
            rows.append(StageStatus(st.name, WOULD_RUN, reason, tuple(found)))
    if study.spec.get("campaign") is None:
        rows.append(StageStatus(CAMPAIGN.name, NOT_ASKED, "no campaign section in the spec", (), "auvctl campaign"))
    else:
        rows.append(_separate_command_status(CAMPAIGN, study, out_dir, remade))
    if study.spec.get("sweep") is not None:  # listed only when asked for (auvctl sweep)
        rows.append(_separate_command_status(SWEEP, study, out_dir, remade))
    return rows


def _separate_command_status(st, study, out_dir, remade: set) -> StageStatus:
    """The status of a stage ``auvctl run`` does not run (campaign, sweep): its own command reruns it."""
    reason, found = stale_changes(st, study, out_dir)
    if reason is None:
        parent = next((p for p in st.parents + st.optional_parents if p in remade), None)
        if parent is not None:
            reason = f"parent artifact '{parent}' would be remade by auvctl run"
    return StageStatus(st.name, UP_TO_DATE if reason is None else WOULD_RUN, reason, tuple(found), f"auvctl {st.name}")
