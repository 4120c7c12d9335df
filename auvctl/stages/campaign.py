"""Stage ``campaign``: Monte Carlo robustness of every controller over the uncertainty set.

Reads ``linearize`` and the design artifacts; runs ``campaign.samples`` samples of
the listed scenarios and controllers (local process pool, or a Dask cluster with
``scheduler``); keeps each finished chunk under ``campaign/<job hash>/`` so an
interrupted campaign resumes; writes ``campaign.yaml`` (success rates with 95 %
intervals, percentiles, worst samples, sensitivities) and ``campaign.npz``
(per-sample values and metrics).

The chunk files used are data files of the artifact: ``campaign.yaml`` records
the sha256 of each (``files``, by path relative to the run folder), so ``auvctl
show campaign.yaml`` and every reader verify them; each chunk also carries its
own hash, checked when a campaign resumes (:mod:`auvctl.campaign.executor`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import contract
from ..artifacts import file_sha256, make_provenance, read_artifact, write_artifact
from ..records import read_record
from ..result_records import CampaignRecord, WorstSampleRecord
from ..campaign.executor import chunk_path, chunk_plan, run_chunks
from ..campaign.statistics import compare_success_rates, summarise
from ..campaign.worker import METRIC_NAMES, CampaignJob, simulate_sample
from ..campaign_records import CampaignResult, CampaignSummary, SuccessComparison
from ..errors import SpecError
from ..simulation.runner import COMPILING_MESSAGE, simulator_needs_compiling
from ..spec import Study, canonical_hash
from . import linearize as linearize_stage
from .simulate import load_controllers, scenarios_from_spec, settings_from_spec

__all__ = ["KIND", "MANIFEST", "run", "build_job"]

KIND = contract.CAMPAIGN.kind
MANIFEST = contract.CAMPAIGN.manifest


def build_job(study: Study, out_dir: Path):
    camp = study.spec["campaign"]
    if camp is None:
        raise SpecError(study.path, "campaign", "a campaign section", "nothing")
    sim = study.spec["simulate"]
    lin_path = Path(out_dir) / linearize_stage.MANIFEST
    lin = read_artifact(lin_path, kind=linearize_stage.KIND)
    lr = read_record(lin)
    ctrls, parents = load_controllers(out_dir, camp["controllers"])
    scen = [sc for sc in scenarios_from_spec(sim) if sc.name in camp["scenarios"]]
    scen.sort(key=lambda sc: camp["scenarios"].index(sc.name))
    job = CampaignJob(vehicle=study.vehicle, x_trim=lr.x_trim,
                      u_trim=lr.u_trim, controllers=tuple(ctrls),
                      scenarios=tuple(scen), settings=settings_from_spec(sim),
                      parameters=tuple(camp["parameters"]), seed=camp["seed"],
                      criteria=camp["pass_criteria"], settling_band=sim["settling_band"],
                      final_window=sim["final_window"])
    parents = [lin_path, *parents]
    key = canonical_hash({"campaign": {k: v for k, v in camp.items() if k not in ("samples", "chunk_size")},
                          "chunk_size": camp["chunk_size"],
                          "simulate": sim, "vehicle": study.vehicle,
                          "parents": [file_sha256(p) for p in parents]})
    return job, parents, key


def run(study: Study, out_dir: Path, command: str = "auvctl campaign", progress=None, *, workers=None,
        scheduler=None, samples=None) -> Path:
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    camp = study.spec["campaign"]
    job, parents, key = build_job(study, out_dir)
    n = samples or camp["samples"]
    folder = out_dir / "campaign" / key[:16]
    where = f"Dask cluster {scheduler}" if isinstance(scheduler, str) else (
        "Dask cluster" if scheduler is not None else f"{workers or 'all'} local worker(s)")
    say(f"campaign: {n} samples x {len(job.scenarios)} scenarios x {len(job.controllers)} controllers on {where}")
    if scheduler is None and simulator_needs_compiling():  # the local workers share numba's disk cache
        say(COMPILING_MESSAGE)
    t0 = time.perf_counter()
    chunks = run_chunks(job, n, camp["chunk_size"], folder, workers=workers, scheduler=scheduler, progress=say)
    wall = time.perf_counter() - t0
    chunks.sort(key=lambda c: int(c["indices"][0]))
    indices = np.concatenate([c["indices"] for c in chunks])
    metrics = np.concatenate([c["metrics"] for c in chunks])
    values = np.concatenate([c["values"] for c in chunks])
    keep = indices < n
    indices, metrics, values = indices[keep], metrics[keep], values[keep]
    names = [p["name"] for p in camp["parameters"]]
    scen = [sc.name for sc in job.scenarios]
    ctrl = [c.name for c in job.controllers]
    sims = len(indices) * len(scen) * len(ctrl)
    stats = summarise(metrics, values, indices, scen, ctrl, names)
    rec = CampaignSummary(
        samples=int(len(indices)), scenarios=scen, controllers=ctrl,
        parameters=camp["parameters"], pass_criteria=camp["pass_criteria"], seed=camp["seed"],
        executed_on=where, wall_time_s=wall,
        simulations=sims,
        throughput_simulations_per_minute=60.0 * sims / wall if wall > 0 else None,
        note_throughput="includes samples resumed from earlier runs when any",
        results={sc: {c: CampaignResult.from_dict(r, f"{MANIFEST}.results.{sc}.{c}") for c, r in per.items()}
                 for sc, per in stats.items()},
        success_comparisons=tuple(SuccessComparison.from_dict(x) for x in compare_success_rates(stats, scen, ctrl)))
    summary = rec.to_dict()
    # the worst sample of each (scenario, controller), re-simulated for its time series
    worst_runs = {}
    for i, sc_name in enumerate(scen):
        for j, c_name in enumerate(ctrl):
            worst = rec.results[sc_name][c_name].worst[0].sample
            res = simulate_sample(job, worst, i, j)
            worst_runs.setdefault(sc_name, {})[c_name] = WorstSampleRecord(
                sample=int(worst), t=res.t, x=res.x, references=res.references, fins=res.fins)
    arrays = CampaignRecord(indices=indices, metrics=metrics, values=values, metric_names=tuple(METRIC_NAMES),
                            parameter_names=tuple(names), scenarios=tuple(scen), controllers=tuple(ctrl),
                            worst=worst_runs).to_npz()
    prov = make_provenance(KIND, command, study, {"campaign": camp, "samples": n, "job_key": key},
                           parents=parents)
    path = write_artifact(out_dir / MANIFEST, prov, summary, arrays,
                          keep=[chunk_path(folder, idx) for idx in chunk_plan(n, camp["chunk_size"])])
    say(f"wrote {path}")
    return path
