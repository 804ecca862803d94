"""A small robustness study, read back with pandas: friction against the torque limit,
the pass rate and the mean path deviation per value.

    python examples/small_sweep.py                         # paper-fig4, 2 x 2 variants
    python examples/small_sweep.py --duration 60 --jobs 2 --out logs/example-sweep
"""

import argparse

import pandas as pd

import harness


def main(argv=None):
    ap = argparse.ArgumentParser(description="A 2 x 2 sweep read back as a DataFrame.")
    ap.add_argument("scenario", nargs="?", default="paper-fig4", help="preset name or YAML path")
    ap.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default="logs/example-sweep", help="study folder (continued if it exists)")
    args = ap.parse_args(argv)

    s = harness.load(args.scenario)
    if args.duration is not None:
        s = harness.override(s, "simulation.duration", args.duration)
    vary = [("physics.friction[0]", "0.2,1.0"), ("physics.max_torque", "40,200")]
    study = harness.sweep(s, vary, out=args.out, jobs=args.jobs, resume=True)

    df = pd.read_parquet(study.results)  # one row per variant
    deviation = df.filter(regex=r"robot\d+_mean_path_deviation").mean(axis=1)
    summary = df.assign(mean_path_deviation=deviation).groupby(["physics.friction[0]", "physics.max_torque"])
    print(summary[["passed", "mean_path_deviation"]].mean().to_string())
    print(f"{study.total} variants, {study.passed} passed; report: {study.report}")


if __name__ == "__main__":
    main()
