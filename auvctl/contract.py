"""The artifact contract: the name of every stage's artifact, in one place.

Each pipeline stage writes one artifact: a manifest ``<stage>.yaml`` (its provenance
``kind`` says what it holds) and, for most, an NPZ file of arrays of the same stem
(:mod:`auvctl.artifacts`). What an artifact is called is defined here once and imported by
its writer (the stage module, whose ``MANIFEST`` and ``KIND`` are these values) and by
every reader (other stages, the simulation loader, the report, the API, export), as DVC
keeps a stage's outputs in one lock entry rather than in each consumer (docs/style.md).
So the report reaches an artifact's name without importing the stage that writes it, and
no module repeats another's manifest name.

This module imports nothing of auvctl: everything may depend on it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ArtifactName", "LINEARIZE", "DESIGN_SMC", "DESIGN_MU", "DESIGN_LQR", "ANALYZE", "SIMULATE", "COMPARE",
           "VARIANTS", "ROBUSTNESS", "SCHEDULE", "MISSION", "REPORT", "CAMPAIGN", "ARTIFACTS", "REPORT_HTML",
           "VARIANTS_FOLDER", "SCHEDULE_FOLDER", "by_manifest"]


@dataclass(frozen=True)
class ArtifactName:
    """Where a stage's artifact lives in a run folder and what kind it is.

    Attributes
    ----------
    stage : str
        The pipeline stage that writes it (``"design mu"``; :data:`auvctl.pipeline.STAGES`).
    manifest : str
        The manifest's file name in the run folder (``"design_mu.yaml"``).
    kind : str
        ``provenance.kind`` of the manifest (``"mu_design"``), checked by
        :func:`auvctl.artifacts.read_artifact` (``kind=``).
    """

    stage: str
    manifest: str
    kind: str

    @property
    def npz(self) -> str:
        """The NPZ data file's name (the manifest's stem; present when the stage writes arrays)."""
        return self.manifest.rsplit(".", 1)[0] + ".npz"

    @property
    def requires(self) -> tuple[str, str]:
        """``(manifest, kind)``, the form of a report section's ``requires`` entry."""
        return (self.manifest, self.kind)


LINEARIZE = ArtifactName("linearize", "linearize.yaml", "linear_model")
DESIGN_SMC = ArtifactName("design smc", "design_smc.yaml", "smc_design")
DESIGN_MU = ArtifactName("design mu", "design_mu.yaml", "mu_design")
DESIGN_LQR = ArtifactName("design lqr", "design_lqr.yaml", "lqr_design")
ANALYZE = ArtifactName("analyze", "analyze.yaml", "analysis")
SIMULATE = ArtifactName("simulate", "simulate.yaml", "simulation")
COMPARE = ArtifactName("compare", "compare.yaml", "comparison")
VARIANTS = ArtifactName("variants", "variants.yaml", "variants")
ROBUSTNESS = ArtifactName("robustness", "robustness.yaml", "robustness")
#: the gain schedule's design points (stage ``schedule``): ``summary.points[]`` with ``name``, ``speed`` [m/s]
#: and ``folder`` (a run folder relative to this one, with linearize and the design artifacts of that point)
SCHEDULE = ArtifactName("schedule", "schedule.yaml", "schedule")
#: missions with outer loops (stage ``mission``): metrics per controller, time series in mission.npz
MISSION = ArtifactName("mission", "mission.yaml", "mission")
REPORT = ArtifactName("report", "report.yaml", "report")
CAMPAIGN = ArtifactName("campaign", "campaign.yaml", "campaign")
SWEEP = ArtifactName("sweep", "sweep.yaml", "sweep")

#: every stage's artifact, in pipeline order (campaign and sweep last: separate commands)
ARTIFACTS = (LINEARIZE, DESIGN_SMC, DESIGN_MU, DESIGN_LQR, ANALYZE, SIMULATE, COMPARE, ROBUSTNESS, VARIANTS, SCHEDULE,
             MISSION, REPORT, CAMPAIGN, SWEEP)
#: the folder of a sweep's run folder that holds one run folder per design point
SWEEP_FOLDER = "sweep"

#: the report's HTML page, a data file of the report artifact
REPORT_HTML = "report.html"
#: the folder of a run folder that holds one run folder per study variant
VARIANTS_FOLDER = "variants"
#: the folder of a run folder that holds one run folder per operating point of the gain schedule
SCHEDULE_FOLDER = "schedule"


def by_manifest(manifest: str) -> ArtifactName:
    """The artifact whose manifest file is called ``manifest`` (``"design_mu.yaml"``).

    Raises
    ------
    KeyError
        No stage writes a manifest of that name.
    """
    for a in ARTIFACTS:
        if a.manifest == manifest:
            return a
    raise KeyError(f"no stage writes a manifest called {manifest!r}; known: "
                   + ", ".join(a.manifest for a in ARTIFACTS))
