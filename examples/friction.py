"""Change the tyre friction and compare: one scenario at several friction coefficients,
each MuJoCo run against the kinematic model (which friction does not touch).

    python examples/friction.py                            # paper-fig4, mu = 1.0 and 0.2
    python examples/friction.py paper-fig5 --mu 1.0 0.5 0.1 --duration 60
"""

import argparse

import harness


def main(argv=None):
    ap = argparse.ArgumentParser(description="Compare the engines at several friction coefficients.")
    ap.add_argument("scenario", nargs="?", default="paper-fig4", help="preset name or YAML path")
    ap.add_argument("--mu", type=float, nargs="+", default=[1.0, 0.2], help="sliding friction coefficients")
    ap.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    args = ap.parse_args(argv)

    base = harness.load(args.scenario)
    if args.duration is not None:
        base = harness.override(base, "simulation.duration", args.duration)
    print("mu     robot  max path dev (m)  max lateral slip (m/s)  reached (mujoco)  mujoco run")
    for mu in args.mu:
        s = harness.override(base, "physics.friction[0]", mu)  # checked like a scenario file
        result = harness.run(s)
        mujoco = result.runs["mujoco"]
        end = mujoco.end  # what ended the run: its reason, time and, for the domain, the robot and constraint
        if end.early:  # the deviations are those of a run cut short, not of a finished one
            where = f", robot {end.exit.robot} in {end.exit.constraint}" if end.exit else ""
            run_text = f"{mujoco.status}: ended at {end.time:.2f} s ({end.reason}{where}), a truncated run"
        else:
            run_text = f"{result.engine_status('mujoco')}: ran to its end ({end.reason}, {end.time:.2f} s)"
        for i, c in enumerate(result.comparison.robots):
            print(f"{mu:<6} {i:<6} {c.max_path_deviation:<17.3f} {c.max_lateral_slip:<23.3f} "
                  f"{mujoco.robots[i].reached_target!s:<17} {run_text}")


if __name__ == "__main__":
    main()
