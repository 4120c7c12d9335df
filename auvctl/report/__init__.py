"""The HTML report of a run folder (``auvctl report``).

The report is a list of chapters, one :class:`~auvctl.report.section.Section`
each, rendered in the order of :data:`SECTIONS` when the artifacts the section
``requires`` exist in the run folder (the stage reads and verifies each of
them with :func:`auvctl.artifacts.read_artifact` first; a stale or edited one
stops the report). A section whose artifacts are absent is left out, with no
placeholder; the summary box lists each pipeline stage as in the report, not in
the run folder (it has a section, its artifacts are absent) or without a report
section in this version.
A provenance appendix (every artifact used and its ancestors) closes the page.

Adding the chapter of a new stage (say ``design mu``, manifest ``design_mu.yaml``,
kind ``mu_design``) takes a template and a context function:

1. ``templates/section_design_mu.j2``: the chapter body (``<h3>`` sub-headings,
   tables, figures via ``{% import "_macros.j2" as m %}`` and ``m.figure``).
   It sees exactly the variables the context function returns (StrictUndefined:
   a missing one is an error, not an empty cell) and is autoescaped.
2. ``auvctl/report/mu_section.py``: ``def mu_context(run) -> dict`` reading
   ``run["design_mu.yaml"].summary`` / ``.arrays`` / ``.provenance`` (figures
   from :mod:`auvctl.report.figures`, SVG text), optionally returning
   ``key_numbers = [(label, value), ...]`` for the summary box, and
   ``SECTION = Section(key="design-mu", title="mu synthesis", stage="design mu",
   requires=(("design_mu.yaml", "mu_design"),), template="section_design_mu.j2",
   context=mu_context)``.
3. One line here: add ``mu_section.SECTION`` to :data:`SECTIONS` at its place in
   the pipeline. A section may require several artifacts (a comparison of two
   designs requires both); ``tests/test_report.py`` renders every registered
   section from a real run folder.
"""

from __future__ import annotations

from . import (analysis_section, campaign_section, comparison_section, linearize_sections, mu_section,
               simulation_section, smc_section, sweep_section, variants_section)
from . import mission_section, robustness_section, schedule_section
from .section import RunData, Section

__all__ = ["SECTIONS", "PIPELINE", "Section", "RunData", "required_artifacts"]

#: Pipeline stages in order (method.md); the summary box says which are present.
PIPELINE = ("linearize", "design smc", "design mu", "analyze", "simulate", "compare", "variants", "schedule", "mission",
            "campaign", "sweep", "robustness")

#: Report chapters in reading order: the pipeline's order (the comparison draws on every chapter before it).
SECTIONS = (
    linearize_sections.VEHICLE,
    linearize_sections.OPEN_LOOP,
    smc_section.SECTION,
    mu_section.SECTION,
    analysis_section.SECTION,
    simulation_section.SECTION,
    comparison_section.SECTION,
    variants_section.SECTION,
    schedule_section.SECTION,
    mission_section.SECTION,
    campaign_section.SECTION,
    sweep_section.SECTION,
    robustness_section.SECTION,
)


def required_artifacts(sections=SECTIONS) -> dict:
    """Every manifest any section needs: {manifest file name: artifact kind}."""
    out = {}
    for section in sections:
        for manifest, kind in section.requires:
            if out.setdefault(manifest, kind) != kind:
                raise ValueError(f"sections disagree on the kind of {manifest}: {out[manifest]} and {kind}")
    return out
