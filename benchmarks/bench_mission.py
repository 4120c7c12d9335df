"""CPU time of a mission run: fixed-point vs scheduled controllers, per controller sample.

    python benchmarks/bench_mission.py RUN_FOLDER SPEC [--repeat 3]

RUN_FOLDER: a run folder with linearize, the designs and (for the scheduled rows) schedule.yaml;
SPEC: the study spec with the mission section (e.g. examples/10_gain_schedule/study.yaml).
Reports the minimum CPU time (time.process_time) over the repetitions, with the load average,
for each controller fixed-point and scheduled, and the share of the compiled plant sample.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from auvctl import contract  # noqa: E402
from auvctl.simulation.mission import simulate_mission  # noqa: E402
from auvctl.simulation.scheduling import ScheduledController  # noqa: E402
from auvctl.spec import load_study  # noqa: E402
from auvctl.stages.mission import _schedule_points, feedforward_table, local_design, mission_from_spec  # noqa: E402
from auvctl.vehicle.compiled import pack  # noqa: E402
from auvctl.vehicle.model import build_model  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("spec")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    study = load_study(a.spec)
    model = build_model(study.vehicle)
    n = model.n_fins
    m = study.spec["mission"]
    mission = mission_from_spec(m)
    ff = feedforward_table(model, study.spec["operating_point"], mission.speeds)
    P = pack(model)
    run = Path(a.run)
    rows = []
    for c in m["controllers"]:
        sets = [("fixed", [local_design(run, "study", c, n)[0]])]
        if (run / contract.SCHEDULE.manifest).exists():
            designs, _, why = _schedule_points(run, c, n)
            if not why:
                sets.append((f"scheduled ({len(designs)} points)", designs))
        for label, designs in sets:
            best, samples = float("inf"), 0
            for _ in range(a.repeat):
                ctrl = ScheduledController(designs, model.fins.max_angle, model.fins.max_rate, 0.05)
                t0 = time.process_time()
                res = simulate_mission(model, ctrl, mission, ff, packed=P)
                best = min(best, time.process_time() - t0)
                samples = res.samples
            rows.append((c, label, samples, best))
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'controller':<12}{'form':<24}{'samples':>8}{'CPU [s]':>10}{'us/sample':>11}")
    for c, label, samples, t in rows:
        print(f"{c:<12}{label:<24}{samples:>8}{t:>10.2f}{1e6 * t / max(samples, 1):>11.0f}")


if __name__ == "__main__":
    main()
