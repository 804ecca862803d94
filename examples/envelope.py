"""The safe envelope of paper-fig4 over the floor's friction: the critical friction below
which a car braking from the paper's initial 5 m/s enters a margin (the requirement
``safe``), on the kinematic engine and on MuJoCo.

    .venv/bin/python examples/envelope.py                 # 6 s runs, about 25 runs per engine
    .venv/bin/python examples/envelope.py --tol 0.005 --out logs/example-envelope
"""

import argparse

import harness


def main(argv=None):
    ap = argparse.ArgumentParser(description="The critical friction of paper-fig4 per engine.")
    ap.add_argument("--tol", type=float, default=0.01, help="resolution, a fraction of the friction range")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default="logs/example-envelope", help="envelope folder (continued if it exists)")
    args = ap.parse_args(argv)

    # the paper's initial 5 m/s meets the first obstacles within a few seconds: 6 s suffice
    s = harness.override(harness.load("paper-fig4"), "simulation.duration", 6.0)
    env = harness.envelope(s, ["physics.friction[0]=0.1:1"], requirements=["safe"], engines=["kinematic", "mujoco"],
                           tol=args.tol, out=args.out, jobs=args.jobs, resume=True)
    for engine, part in env.engines.items():
        crossings = part["seeds"][0]["crossings"]
        if not crossings:
            print(f"{engine}: safe over the whole range ({part['runs']} runs)")
        for c in crossings:
            side = "above" if c["holds"] == "above" else "below"
            print(f"{engine}: safe {side} friction {c['value']:.3f} ({part['runs']} runs)")
    print(f"plot: {env.out / 'envelope.png'}")


if __name__ == "__main__":
    main()
