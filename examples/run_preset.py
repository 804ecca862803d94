"""Run a preset on both engines and plot one quantity: the Lyapunov function L(x) = sum of L_i.

    python examples/run_preset.py                          # paper-fig4, its full duration
    python examples/run_preset.py paper-fig5 --duration 30 --out logs/example-run
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import harness  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description="Run a preset and plot L(x) over time.")
    ap.add_argument("scenario", nargs="?", default="paper-fig4", help="preset name or YAML path")
    ap.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    ap.add_argument("--out", default="logs/example-run", help="run folder; lyapunov.png goes there too")
    args = ap.parse_args(argv)

    s = harness.load(args.scenario)
    if args.duration is not None:
        s = harness.override(s, "simulation.duration", args.duration)
    result = harness.run(s)  # both engines, compared and judged; nothing written yet

    fig, ax = plt.subplots(figsize=(7, 4))
    for engine, run in result.runs.items():  # run.lyapunov is (T, n): L_i per logged row
        ax.plot(run.t, run.lyapunov.sum(axis=1), label=engine)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("L(x)")
    ax.set_title(f"{s.name}: the Lyapunov function on both engines")
    ax.legend()
    out = result.write(args.out)  # summary.json, <engine>.parquet, report.txt, paths.png
    fig.savefig(out / "lyapunov.png")
    for engine, run in result.runs.items():
        total = run.lyapunov.sum(axis=1)
        print(f"{engine}: L(x) from {total[0]:.4g} to {total[-1]:.4g} over {run.t[-1]:.1f} s")
    print(f"passed: {result.passed}; plot: {out / 'lyapunov.png'}")


if __name__ == "__main__":
    main()
