"""The bench rows of the requirements: their evaluation's cost against a MuJoCo run, and
what RTAMT (the reference STL monitor) would cost instead."""

from __future__ import annotations

import time

import numpy as np

from harness.bench.table import row


def requirements_row(s, runs, mujoco_cpu: float, repeats: int = 5) -> dict:
    """The scenario's requirements (the three defaults on a preset) evaluated on both
    engines' runs, against the MuJoCo run's CPU time ``mujoco_cpu`` (s; median of ``repeats``)."""
    from harness.compare.requirements import evaluate_requirements

    costs = []
    for _ in range(repeats):
        started = time.process_time()
        evaluate_requirements(s, runs)
        costs.append(time.process_time() - started)
    cost = float(np.median(costs))
    return row(f"requirements: evaluation / mujoco run, {s.name} ({len(s.requirements)} requirements, both engines)",
               100.0 * cost / mujoco_cpu, "% of CPU s", "<= 5",
               note=f"{1e3 * cost:.1f} ms against the run's {mujoco_cpu:.2f} s; median of {repeats}")


def rtamt_rows(s, kin, mujoco_cpu: float) -> list[dict]:
    """What RTAMT (the reference STL monitor, where installed) costs for ``safe`` and
    ``arrives`` on the kinematic run (its rows are evenly spaced, as RTAMT's discrete time
    needs), against ``harness.stl`` on the same and against the MuJoCo run's CPU time."""
    try:
        import rtamt
    except ImportError:
        return []
    from harness import stl
    from harness.compare.requirements import run_signals

    targets = np.array([r.target for r in s.robots])
    sig = run_signals(kin, targets, ["clearance", "distance_to_target"])
    texts = ["always (clearance >= 0)", f"eventually[0:{s.simulation.duration:g}] (distance_to_target <= {{r}})"]

    def theirs():
        for i, robot in enumerate(s.robots):
            for text in texts:
                spec = rtamt.StlDiscreteTimeSpecification()
                for name in sig:
                    spec.declare_var(name, "float")
                spec.set_sampling_period(s.simulation.log_interval, "s", 0.1)
                spec.spec = text.format(r=robot.target_radius)
                spec.parse()
                spec.evaluate({"time": kin.t.tolist(), **{k: v[:, i].tolist() for k, v in sig.items()}})

    def ours():
        def names(name: str) -> stl.NameKind:
            return "constant" if name == "r" else "signal"

        for i, robot in enumerate(s.robots):
            for text in texts:
                f = stl.parse(text.format(r="r"), names)
                stl.evaluate(f, kin.t, {k: v[:, i] for k, v in sig.items()}, {"r": robot.target_radius})

    cost = {}
    for name, fn in (("rtamt", theirs), ("ours", ours)):
        started = time.process_time()
        fn()
        cost[name] = time.process_time() - started
    return [row(f"requirements: RTAMT / harness.stl, safe and arrives on the kinematic run of {s.name}",
                cost["rtamt"] / cost["ours"], "ratio", note="CPU s (the same formulas, samples and values)"),
            row(f"requirements: RTAMT's cost / mujoco run, {s.name}, safe and arrives on one engine",
                100.0 * cost["rtamt"] / mujoco_cpu, "% of CPU s", note="why harness.stl evaluates them: above 10 %")]


def requirement_rows(s, kin, runs, mujoco_cpu: float) -> list[dict]:
    """The requirement rows of ``s``: ``runs`` (both engines), ``kin`` its kinematic run,
    ``mujoco_cpu`` the MuJoCo run's CPU s."""
    return [requirements_row(s, runs, mujoco_cpu), *rtamt_rows(s, kin, mujoco_cpu)]
