"""Physics time step against outcomes and speed, on the paper presets (how the default was chosen).

For each preset and each time step h it runs the MuJoCo engine and compares the run
with the one at the reference step (the first given): per robot the arrival time
difference (s) and the path deviation between the two MuJoCo runs (m, arc-length
resampled, max = Hausdorff), the change of the twin comparison's max path deviation
(against the kinematic run), collisions and landmarks; and the speed as simulated
seconds per CPU second of this process (CPU time, not wall time, so that other work on
the machine counts less), with its ratio to the reference step's.

    python tools/timestep_study.py paper-fig4 paper-fig5 --steps 0.002 0.004 0.005 [--json out.json]

A step is acceptable when every robot arrives within 0.5 s of the reference run and
deviates from it by at most 0.1 m, on every preset.
"""

from __future__ import annotations

import argparse
import json
import time

from harness.compare.metrics import compare, path_deviation
from harness.engines.kinematic import run_kinematic
from harness.engines.mujoco import run_mujoco
from harness.scenario import load, override

ARRIVAL_TOLERANCE = 0.5  # s
DEVIATION_TOLERANCE = 0.1  # m


def timed(fn, s):
    started = time.process_time()
    run = fn(s)
    return run, time.process_time() - started


def study(preset: str, steps: list[float], extra: list[tuple[str, str]]) -> list[dict]:
    base = load(preset)
    for key, value in extra:
        base = override(base, key, value)
    kin = run_kinematic(base)
    rows, ref = [], None
    for h in steps:
        s = override(base, "physics.timestep", h)
        run, cpu = timed(run_mujoco, s)
        twin = compare(s, kin, run)
        row = {"preset": preset, "timestep": h, "substeps": s.physics.substeps, "failure": run.failure,
               "simulated_s": float(run.t[-1]), "cpu_s": cpu, "sim_per_cpu_s": float(run.t[-1]) / cpu,
               "collisions": [r.collisions for r in run.robots],
               "arrival": [r.arrival_time for r in run.robots],
               "twin_max_deviation": [r.max_path_deviation for r in twin.robots]}
        if ref is None:
            ref = (run, row)
        ref_run, ref_row = ref
        row["speed_vs_ref"] = row["sim_per_cpu_s"] / ref_row["sim_per_cpu_s"]
        row["arrival_diff"] = [None if a is None or b is None else a - b
                               for a, b in zip(row["arrival"], ref_row["arrival"], strict=True)]
        row["deviation_vs_ref"] = [path_deviation(ref_run.state[:, i, :2], run.state[:, i, :2])[1]
                                   for i in range(s.n_robots)]
        row["twin_deviation_change"] = [a - b for a, b in zip(row["twin_max_deviation"],
                                                               ref_row["twin_max_deviation"], strict=True)]
        row["same_landmarks"] = all([v.landmark for v in a.visited] == [v.landmark for v in b.visited]
                                    for a, b in zip(run.robots, ref_run.robots, strict=True))
        row["acceptable"] = (run.failure is None and row["same_landmarks"]
                             and all(d is not None and abs(d) <= ARRIVAL_TOLERANCE for d in row["arrival_diff"])
                             and max(row["deviation_vs_ref"]) <= DEVIATION_TOLERANCE)
        rows.append(row)
        print(f"{preset} h={h * 1e3:g} ms: {row['sim_per_cpu_s']:.2f} sim s/CPU s (x{row['speed_vs_ref']:.2f}), "
              f"arrival diff {row['arrival_diff']}, deviation vs ref {[round(d, 3) for d in row['deviation_vs_ref']]}"
              f" m, twin max dev {[round(d, 3) for d in row['twin_max_deviation']]}, collisions "
              f"{row['collisions']}, acceptable {row['acceptable']}", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--steps", nargs="+", type=float, default=[0.002, 0.004, 0.005])
    ap.add_argument("--set", nargs=2, action="append", default=[], metavar=("KEY", "VALUE"),
                    help="override a scenario key for every run (e.g. physics.speculative false)")
    ap.add_argument("--json", help="write the rows here")
    args = ap.parse_args()
    rows = [row for p in args.presets for row in study(p, args.steps, args.set)]
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
