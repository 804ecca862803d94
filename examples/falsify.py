"""A falsification: search paper-fig4's floor friction and initial speed for a run in which
a protective disc enters a margin (the requirement ``safe`` violated), and replay the
worst counterexample found.

    .venv/bin/python examples/falsify.py                  # 24 MuJoCo runs of 6 s, a few seconds each batch
    .venv/bin/python examples/falsify.py --budget 60 --method tpe --out logs/example-falsify
"""

import argparse

import harness


def main(argv=None):
    ap = argparse.ArgumentParser(description="Falsify paper-fig4's safe requirement over friction and speed.")
    ap.add_argument("--budget", type=int, default=24, help="MuJoCo runs")
    ap.add_argument("--method", default="tpe", choices=("cma", "tpe", "random", "sobol"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default="logs/example-falsify", help="search folder (a new one: remove it first)")
    args = ap.parse_args(argv)

    # the paper's initial 5 m/s meets the first obstacles within a few seconds: 6 s suffice
    s = harness.override(harness.load("paper-fig4"), "simulation.duration", 6.0)
    outcome = harness.falsify(s, ["physics.friction[0]=0.1:1", "robots[*].speed=0:5"], requirements=["safe"],
                              budget=args.budget, method=args.method, seed=args.seed, jobs=args.jobs, out=args.out)
    if not outcome.falsified:
        print(f"no counterexample in {outcome.runs} runs; best robustness {outcome.best:.3f} m")
        return
    worst = outcome.worst
    print(f"{len(outcome.counterexamples)} counterexamples in {outcome.runs} runs, the first after "
          f"{outcome.evaluations_to_first}; the worst: friction {worst['physics.friction[0]']:.3f}, "
          f"speed {worst['robots[*].speed']:.2f} m/s, safe violated by {-worst['objective']:.3f} m")
    replay = harness.run(harness.load(outcome.out / worst["counterexample"]))
    safe = replay.requirements["mujoco"]["safe"]
    print(f"replayed: robustness {safe.robustness:.6f} m, robot {safe.robot} at t = {safe.time:.2f} s")


if __name__ == "__main__":
    main()
