"""The compiled control period (``harness.compiled.period``, ``harness.engines.compiled_loop``)
and the planar engines' compiled plant and loop (``harness.compiled.planar``,
``harness.compiled.planar_loop``, ``harness.engines.compiled_planar``) against the numpy
reference they replace: kernel by kernel on inputs that reach every branch, then whole
runs, alone and in batches of variants that differ.

Tolerances: the kernels call the C library's tan, atan, atan2 and hypot where numpy may
use its own vectorised ones (SVML on AVX-512 machines), which differ by an ulp or two;
a single kernel is therefore equal to 1e-14 relative (a few ulps), not bit for bit, and
its flags are equal. Over a closed loop those ulps pass through the contacts; 10 s of
paper-fig4 measured 1.3e-14 m in the state and 3.8e-12 N m in the torques: the loop is
checked to 1e-9 (state) and 1e-7 (every channel), a thousand times that.

The planar plant's period (up to 40 RK4 steps) goes through the same ulps without
contacts: checked to 1e-12 relative, its readouts to 1e-14. Nor do contacts amplify them
over a planar run: the whole of paper-fig4 (168 s) measured 4e-14 m (bicycle) and
2.5e-13 m (single-track) in the state and 1.6e-11 N m in the torques, 8 s on ice
2e-11 m, the largest seen; the planar runs are checked with the MuJoCo loop's
``assert_runs_agree``, 50 times that and more. Events, endings, failure reasons and
waypoints are equal throughout.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("numba")

import models  # noqa: E402
from harness.compiled import period as P  # noqa: E402
from harness.engines import mapping, rows  # noqa: E402
from harness.engines import mujoco as mujoco_engine  # noqa: E402
from harness.engines.compiled_loop import CompiledBatchRun  # noqa: E402
from harness.engines.mujoco_loop import BatchRun  # noqa: E402
from harness.engines.problem import at_rest  # noqa: E402
from harness.scenario import load, override  # noqa: E402

RTOL = 1e-14


@pytest.fixture(autouse=True)
def compiled_on(monkeypatch):
    monkeypatch.setenv("LBCS_HARNESS_COMPILED", "1")


def close(a, b, rtol=RTOL, atol=0.0):
    np.testing.assert_allclose(a, b, rtol=rtol, atol=atol, equal_nan=True)


def random_mapping(rng, B, n):
    def u(lo, hi):
        return rng.uniform(lo, hi, (B, n))

    return mapping.MappingParams(
        wheelbase=u(0.3, 1.5), max_steer=u(0.3, 0.7), steer_rate=u(1.0, 6.0), max_torque=u(0.5, 8.0),
        effective_mass=u(5.0, 30.0), wheel_radius=u(0.05, 0.2), speed_kp=u(1.0, 8.0), speed_ki=u(0.0, 4.0),
        turn_speed_cap=u(0.2, 1.5), turn_floor=rng.random((B, n)) < 0.7, leash=u(0.1, 2.0), yaw_leash=u(0.1, 2.0))


def test_mapping_kernel_equals_map_controls_on_every_branch():
    """Random references and accelerations that reach the floor on and off, the torque,
    steering and rate limits, omega* = 0 and v_cmd = 0 (steering +-pi/2, clamped), over
    20 periods of the reference model."""
    rng = np.random.default_rng(7)
    B, n, dt = 6, 9, 0.02
    mp = random_mapping(rng, B, n)
    v0, w0 = rng.normal(0, 1.5, (B, n)), rng.normal(0, 1.0, (B, n))
    v0[0, :3], w0[1, :3] = 0.0, 0.0
    ref = mapping.MappingState.start(v0, w0)
    mine = mapping.MappingState.start(v0, w0)
    packed = P.pack_mapping(mp)
    active = np.ones(B, dtype=bool)
    seen = np.zeros(4, dtype=bool)
    out, flags = np.zeros((B, n, 3)), np.zeros((B, n, 4), dtype=bool)
    for k in range(20):
        sigma = rng.normal(0, 30.0 if k % 3 else 0.5, (B, n, 2))
        sigma[1, :3, 1] = -ref.omega_ref[1, :3] / dt  # omega* = 0 exactly
        measured = np.zeros((B, n, 5))
        measured[..., 3], measured[..., 4] = rng.normal(0, 1.5, (B, n)), rng.normal(0, 1.0, (B, n))
        measured[1, :3, 4] = 0.0
        cmd = mapping.map_controls(sigma[..., 0], sigma[..., 1], measured[..., 3], measured[..., 4], ref, mp, dt)
        P.command(sigma, measured, active, packed, mine.v_ref, mine.omega_ref, mine.steer, mine.integral,
                  mine.direction, dt, out, flags)
        close(out[..., 0], cmd.torque)
        close(out[..., 1], cmd.steer)
        close(out[..., 2], cmd.v_cmd)
        expected = np.stack([cmd.at_torque_limit, cmd.at_steer_limit, cmd.at_rate_limit, cmd.floor_active], -1)
        np.testing.assert_array_equal(flags, expected)
        seen |= expected.reshape(-1, 4).any(axis=0) & ~expected.reshape(-1, 4).all(axis=0)
        for name in ("v_ref", "omega_ref", "steer", "integral", "direction"):
            close(getattr(mine, name), getattr(ref, name))
    assert seen.all(), "every flag both on and off somewhere"


def test_full_lock_is_the_steering_limit_itself_in_both_mappings():
    """Under the turn-speed floor below its cap the wanted angle is +-phi_max exactly, not
    atan(tan(phi_max)), which lands an ulp either side (numpy's and the C library's
    apart): the command is the limit and the clamp's flag stays off, in numpy and in the
    kernel, for 400 limits and yaw rates, turning and driving both ways."""
    rng = np.random.default_rng(8)
    B, n, dt = 20, 20, 0.02
    mp = dataclasses.replace(random_mapping(rng, B, n), turn_floor=np.ones((B, n), dtype=bool),
                             turn_speed_cap=np.full((B, n), 50.0), steer_rate=np.full((B, n), 1e3))
    assert (np.arctan(np.tan(mp.max_steer)) != mp.max_steer).any()  # the ulp that made the flag a coin toss
    v0 = rng.choice([0.01, -0.01], (B, n))  # the floor's direction, held below HOLD_SPEED
    w0 = rng.uniform(0.2, 2.0, (B, n)) * rng.choice([1.0, -1.0], (B, n))
    measured = np.zeros((B, n, 5))
    measured[..., 3], measured[..., 4] = v0, w0
    sigma = np.zeros((B, n, 2))
    ref, mine = mapping.MappingState.start(v0, w0), mapping.MappingState.start(v0, w0)
    cmd = mapping.map_controls(sigma[..., 0], sigma[..., 1], v0, w0, ref, mp, dt)
    out, flags = np.zeros((B, n, 3)), np.zeros((B, n, 4), dtype=bool)
    P.command(sigma, measured, np.ones(B, dtype=bool), P.pack_mapping(mp), mine.v_ref, mine.omega_ref, mine.steer,
              mine.integral, mine.direction, dt, out, flags)
    lock = np.sign(w0) * np.sign(v0) * mp.max_steer
    assert cmd.floor_active.all() and flags[..., 3].all()
    np.testing.assert_array_equal(cmd.steer, lock)
    np.testing.assert_array_equal(out[..., 1], lock)
    assert not cmd.at_steer_limit.any() and not flags[..., 1].any()


def test_mapping_kernel_leaves_inactive_variants_alone():
    rng = np.random.default_rng(3)
    mp = random_mapping(rng, 2, 3)
    st = mapping.MappingState.start(np.ones((2, 3)), np.zeros((2, 3)))
    before = st.v_ref.copy()
    out = np.full((2, 3, 3), 7.0)
    P.command(np.ones((2, 3, 2)), np.zeros((2, 3, 5)), np.array([True, False]), P.pack_mapping(mp), st.v_ref,
              st.omega_ref, st.steer, st.integral, st.direction, 0.02, out, np.zeros((2, 3, 4), dtype=bool))
    assert np.all(out[1] == 7.0) and np.all(st.v_ref[1] == before[1]) and np.all(st.v_ref[0] != before[0])


def test_mapping_fields_follow_mapping_params():
    assert P.MAPPING_FIELDS == tuple(f.name for f in mapping.MappingParams.__dataclass_fields__.values())


def test_ackermann_kernel_equals_models_ackermann():
    rng = np.random.default_rng(1)
    delta = np.concatenate([rng.uniform(-1.4, 1.4, 200), [0.0, -0.0, 1.5, -1.5]])
    B = len(delta)
    out = np.zeros((B, 1, 3))
    out[:, 0, 1] = delta
    mp = np.zeros((B, 1, 12))
    mp[:, 0, P.M_WHEELBASE] = 0.9
    ctrl = np.zeros((B, 4))
    P.actuate(out, mp, np.full((B, 1), 0.6), np.ones(B, dtype=bool), np.array([[0, 1, 2, 3]]), ctrl)
    left, right = models.ackermann(delta, 0.9, 0.6)
    close(ctrl[:, 2], left)
    close(ctrl[:, 3], right)


def test_rises_kernel_equals_lyapunov_rises_with_numpys_sum_order():
    """Nine and seventeen robots: numpy sums rows of 8 or more in 8 partial sums, so a
    sequential sum would differ in the last bits; NaN terms, switches and inactive
    variants included."""
    rng = np.random.default_rng(5)
    for n in (2, 9, 17):
        B = 4
        ref, mine = rows.LyapunovRises(n, B, threshold=1e-3), rows.LyapunovRises(n, B, threshold=1e-3)
        for k in range(60):
            now = np.abs(rng.normal(10.0, 3.0, (B, n))) * (1 + 1e-3 * rng.normal(size=(B, n)))
            if k == 30:
                now[2, 1] = np.nan
            active = rng.random(B) < 0.8
            if k % 17 == 0:
                ref.switch(1)
                mine.switch(1)
            ref.add(now, active)
            P.rises(now, active, mine.threshold, mine.scale, mine.previous, mine.count, mine.largest,
                    mine.count_robot, mine.largest_robot)
        for b in range(B):
            assert ref.summary(b) == mine.summary(b) or np.isnan(ref.scale[b])
        np.testing.assert_array_equal(mine.count, ref.count)
        np.testing.assert_array_equal(mine.count_robot, ref.count_robot)
        np.testing.assert_array_equal(mine.largest, ref.largest)
        np.testing.assert_array_equal(mine.scale, ref.scale)


def test_row_sum_follows_numpy_order():
    rng = np.random.default_rng(2)
    for n in (1, 2, 7, 8, 9, 15, 16, 17, 40, 129, 300):
        a = rng.normal(size=n) * 10.0 ** rng.integers(-8, 8, n)
        assert P._row_sum(a) == np.add.reduce(a), n
        rows2d = np.stack([a, a[::-1]])
        assert P._row_sum(rows2d[1]) == rows2d.sum(axis=1)[1], n  # the order of a row of a (B, n) array


def batch_of(name="paper-fig4", **over):
    s = load(name)
    for key, value in over.items():
        s = override(s, key, value)
    return CompiledBatchRun([mujoco_engine.Problem.of(s)], 1)


def test_sense_equals_car_reader_essentials_and_flags_near():
    run = batch_of()
    sd = run.sensordata
    measured, contacts, upright = run.reader.essentials(sd)
    noise = np.random.default_rng(0).normal(size=measured.shape)
    m, e, c, u = (np.empty_like(measured), np.empty_like(measured), np.empty_like(contacts),
                  np.empty_like(upright))
    wp = measured[..., :2].copy()
    far = P.sense(sd, run.reader.addresses()["essential"], noise, run.active, wp + 5.0, np.full(c.shape, 1.0), m, e, c, u)
    assert far == 0
    close(m, measured)
    close(e, measured + noise)
    np.testing.assert_array_equal(c, contacts)
    close(u, upright)
    wp[0, 1] += 0.5  # robot 1 within 1 m of its waypoint
    assert P.sense(sd, run.reader.addresses()["essential"], noise * 0, run.active, wp, np.full(c.shape, 1.0),
                   m, e, c, u) == P.NEAR


def test_tyre_kernel_equals_the_schedule():
    run = batch_of(**{"physics.tyre.model": "compliant"})
    assert run.tyres.together
    run.batch.step(ids=run.ids, nstep=20)  # the cars drive off at their start speeds
    speeds = run.reader.wheel_speeds(run.sensordata)
    expected = -models.tyre.friction_damping(speeds, run.tyres.gain, run.tyres.min_speed)
    a = run.reader.addresses()
    damping = np.zeros_like(expected)
    P.tyre_damping(run.sensordata, a["linvel"], a["angvel"], a["quat"], run.reader.wheel_offset, run.tyres.gain,
                   run.tyres.min_speed, run.active, damping)
    close(damping, expected)
    assert np.ptp(damping) > 0  # the wheels' speeds differ: not a constant


def test_write_damping_writes_each_models_own_memory():
    # two variants: each model's second column at its wheels' pairs, nothing else, and the
    # model itself (not a copy) changed; the first column and the other model untouched
    s = override(load("paper-fig4"), "physics.tyre.model", "compliant")
    run = CompiledBatchRun([mujoco_engine.Problem.of(s), mujoco_engine.Problem.of(s)], 1)
    pairs = run.tyres.pairs
    before = [np.array(m.pair_solreffriction) for m in run.models]
    addresses = P.model_array_addresses([m.pair_solreffriction for m in run.models])
    assert addresses.shape == (len(run.models), 2) and addresses[0, 1] == run.models[0].npair
    damping = -np.arange(1.0, pairs.size + 1).reshape(pairs.shape)  # a distinct value per wheel
    P.write_damping(addresses[0], pairs, damping)
    after = run.models[0].pair_solreffriction
    expected = before[0].copy()
    expected[pairs.reshape(-1), 1] = damping.reshape(-1)
    np.testing.assert_array_equal(after, expected)
    np.testing.assert_array_equal(run.models[1].pair_solreffriction, before[1])
    with pytest.raises(ValueError, match="C-contiguous float64"):
        P.model_array_addresses([np.zeros((4, 4))[:, ::2]])


def runs_both(s, monkeypatch, **kw):
    out = {}
    for flag in ("0", "1"):
        monkeypatch.setenv("LBCS_HARNESS_COMPILED", flag)
        out[flag] = mujoco_engine.run_batch(s, nthread=1, **kw) if isinstance(s, list) else mujoco_engine.run_mujoco(s)
    return out["0"], out["1"]


def assert_runs_agree(a, b):
    assert a.failure == b.failure
    ea, eb = a.end, b.end  # the same end data: reason, time, the exit's robot and constraint, its numbers
    assert (ea.reason, ea.time, ea.message, ea.exits) == (eb.reason, eb.time, eb.message, eb.exits)
    assert (ea.exit is None) == (eb.exit is None)
    if ea.exit is not None:
        assert (ea.exit.robot, ea.exit.constraint, ea.exit.time) == (eb.exit.robot, eb.exit.constraint, eb.exit.time)
        assert (ea.exit.clearance is None) == (eb.exit.clearance is None)  # None for a limit
        np.testing.assert_allclose([ea.exit.value, ea.exit.clearance or 0.0], [eb.exit.value, eb.exit.clearance or 0.0],
                                   rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-9)
    assert a.columns.keys() == b.columns.keys()
    for name in a.columns:
        np.testing.assert_allclose(a.columns[name], b.columns[name], rtol=1e-9, atol=1e-7, equal_nan=True,
                                   err_msg=name)
    np.testing.assert_array_equal(a.waypoint, b.waypoint)
    assert a.events == b.events
    for ra, rb in zip(a.robots, b.robots, strict=True):
        assert (ra.selected_landmarks, ra.visited, ra.reached_target, ra.collisions) == (
            rb.selected_landmarks, rb.visited, rb.reached_target, rb.collisions)
        np.testing.assert_allclose([ra.final_distance, ra.min_clearance], [rb.final_distance, rb.min_clearance],
                                   rtol=0, atol=1e-9)
        assert (ra.arrival_time is None) == (rb.arrival_time is None)
    info_a = {k: v for k, v in a.info.items() if k != "compiled"}
    info_b = {k: v for k, v in b.info.items() if k != "compiled"}
    assert info_a.keys() == info_b.keys()
    for k in info_a:
        if isinstance(info_a[k], str):
            assert info_a[k] == info_b[k], k
        else:
            np.testing.assert_allclose(info_a[k], info_b[k], rtol=1e-9, atol=1e-12, err_msg=k)
    assert (a.bodies is None) == (b.bodies is None)  # the planar engines have none
    for name in a.bodies or {}:
        np.testing.assert_allclose(a.bodies[name][0], b.bodies[name][0], atol=1e-9)


def test_compiled_loop_equals_numpy_loop_on_paper_fig4(monkeypatch):
    s = override(load("paper-fig4"), "simulation.duration", 10.0)
    numpy_run, compiled_run = runs_both(s, monkeypatch)
    assert compiled_run.info["compiled"] and not numpy_run.info["compiled"]
    assert any(e.kind == "clamp" for e in compiled_run.events)
    assert_runs_agree(numpy_run, compiled_run)


def test_compiled_loop_gives_numpys_end_where_a_car_cannot_brake(monkeypatch):
    """paper-fig4 at friction 0.2: robot 1 enters obstacle 12's margin at 0.7 s on both
    loops, with the same end data (the README study's violated runs)."""
    s = override(override(load("paper-fig4"), "simulation.duration", 3.0), "physics.friction[0]", 0.2)
    numpy_run, compiled_run = runs_both(s, monkeypatch)
    assert compiled_run.info["compiled"] and not numpy_run.info["compiled"]
    end = compiled_run.end
    assert (end.reason, end.exit.robot, end.exit.constraint) == ("left_domain", 1, "obstacles[12]")
    assert end.time == pytest.approx(0.7) and compiled_run.status == "violated"
    assert_runs_agree(numpy_run, compiled_run)


def test_watch_flags_each_reason_and_new_contacts_only():
    B, n = 6, 2
    measured = np.zeros((B, n, 5))
    upright, mins = np.ones((B, n)), np.ones((B, n, 5))
    warning = np.zeros((B, 3, 2), dtype=np.int32)
    measured[1, 0, 3] = np.nan  # non-finite state
    upright[2, 1] = 0.4  # flipped
    warning[3, 2, 1] = 1  # a MuJoCo warning
    mins[4, 1, 2] = 0.0  # on the border of D: outside
    active = np.array([True, True, True, True, True, False])
    mins[5, 0, 0] = -1.0  # inactive: never flagged
    contacts = np.zeros((B, n))
    contacts[0, 1] = contacts[5, 0] = 2.0
    in_contact = np.zeros((B, n), dtype=bool)
    collisions = np.zeros((B, n), dtype=np.int64)
    new, suspect = np.zeros((B, n), dtype=bool), np.zeros(B, dtype=bool)
    flags = P.watch(measured, upright, warning, mins, active, contacts, in_contact, collisions, new, suspect)
    assert flags == P.NEW_CONTACT | P.SUSPECT
    np.testing.assert_array_equal(suspect, [False, True, True, True, True, False])
    assert new[0, 1] and new.sum() == 1 and collisions[0, 1] == 1 and collisions.sum() == 1
    assert in_contact[0, 1] and in_contact[5, 0]  # the state is followed for every variant
    again = P.watch(measured, upright, warning * 0, mins * 0 + 1, active, contacts, in_contact, collisions, new,
                    suspect)
    measured[1, 0, 3] = 0.0
    assert again == P.SUSPECT and collisions.sum() == 1  # still touching: no new contact


def test_ends_at_duration_failure_and_rest_only_at_logged_instants():
    B, n = 4, 1
    measured = np.zeros((B, n, 5))
    goal, radius = np.zeros((B, n, 2)), np.ones((B, n))
    wp_index = np.full((B, n), -1)
    rest_speed = np.full(B, 0.1)
    v_ref = np.zeros((B, n))
    v_ref[3] = 0.5  # in its target and still, but the reference still drives: not at rest
    ticks = np.array([10, 100, 100, 100])
    failed = np.array([False, True, False, False])
    active = np.ones(B, dtype=bool)
    ending = np.zeros(B, dtype=bool)
    args = (ticks, failed, active, measured, wp_index, goal, radius, rest_speed, v_ref, ending)
    assert P.ends(10, False, *args) == P.ENDING
    np.testing.assert_array_equal(ending, [True, True, False, False])
    P.ends(11, True, *args)
    np.testing.assert_array_equal(ending, [True, True, True, False])
    expected = at_rest(measured[..., :2], wp_index, goal, radius, rest_speed[:, None], measured[..., 3], v_ref)
    np.testing.assert_array_equal(ending[2:], expected[2:])


def test_compiled_loop_equals_numpy_loop_with_noise_delay_and_variants_ending_apart(monkeypatch):
    base = override(load("paper-fig4"), "simulation.duration", 6.0)
    noisy = override(override(base, "physics.sensor_noise", [0.02, 0.02, 0.01, 0.05, 0.02]), "seed", 4)
    short = override(base, "simulation.duration", 3.0)
    for batch in ([base, noisy, short], [override(base, "physics.actuation_delay", 0.1), short]):
        numpy_runs, compiled_runs = runs_both(batch, monkeypatch)
        for a, b in zip(numpy_runs, compiled_runs, strict=True):
            assert_runs_agree(a, b)
        assert compiled_runs[-1].t[-1] == pytest.approx(3.0)


def test_compiled_loop_equals_numpy_loop_on_the_rigid_tyre_and_a_blow_up(monkeypatch):
    rigid = override(override(load("paper-fig4"), "simulation.duration", 4.0), "physics.tyre.model", "rigid")
    assert_runs_agree(*runs_both(rigid, monkeypatch))
    unstable = override(override(rigid, "physics.timestep", 0.2), "physics.control_period", 0.2)
    a, b = runs_both(unstable, monkeypatch)
    assert a.failure is not None
    assert_runs_agree(a, b)


def test_the_kernel_cache_folder_changes_with_any_kernel_module(tmp_path):
    """numba checks a cached kernel against its own file only; the period kernel calls
    kernels of two other files, so the cache folder is named after all three (an edit
    to period.py alone once left the old period compiled into the loop's kernel)."""
    import shutil
    from pathlib import Path

    import numba

    from harness import compiled

    source = Path(compiled.__file__).parent
    for name in compiled.KERNEL_MODULES:
        shutil.copy(source / name, tmp_path / name)
    before = compiled.kernel_digest(tmp_path)
    assert before == compiled.kernel_digest(source)
    assert numba.core.config.CACHE_DIR.endswith(f"numba-{before}")
    assert compiled.configure_cache(str(source / "period.py"))  # unchanged since: cached
    for name in compiled.KERNEL_MODULES:
        original = (tmp_path / name).read_text()
        (tmp_path / name).write_text(original + "\n# edited\n")
        assert compiled.kernel_digest(tmp_path) != before, name
        (tmp_path / name).write_text(original)


def test_stale_kernel_caches_are_removed_and_the_chosen_one_kept(tmp_path):
    """Each edit or upgrade leaves a cache folder: those no process chose for
    STALE_CACHE_DAYS go, a younger one of another checkout stays, the chosen one is
    marked as used now, and other files are never touched."""
    import os

    from harness import compiled

    now = 1_800_000_000.0
    day = 86400.0
    folders = {name: tmp_path / name for name in ("numba-old", "numba-young", "numba-now", "keep-me")}
    for name, age in (("numba-old", 15), ("numba-young", 13), ("numba-now", 30), ("keep-me", 90)):
        folders[name].mkdir()
        (folders[name] / "index.nbi").write_bytes(b"x")
        os.utime(folders[name], (now - age * day, now - age * day))
    removed = compiled.prune_caches(folders["numba-now"], now=now)
    assert removed == [folders["numba-old"]]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep-me", "numba-now", "numba-young"]
    assert folders["numba-now"].stat().st_mtime == now and (folders["numba-now"] / "index.nbi").exists()
    later = compiled.prune_caches(tmp_path / "numba-new", now=now + 14.5 * day)
    assert set(later) == {folders["numba-now"], folders["numba-young"]}  # 14.5 and 27.5 days unchosen


def test_a_new_process_prunes_the_cache_folder_it_chooses_beside(tmp_path):
    import os
    import subprocess
    import sys
    import time

    stale = tmp_path / "numba-0000000000000000"
    stale.mkdir()
    long_ago = time.time() - 30 * 86400
    os.utime(stale, (long_ago, long_ago))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    subprocess.run([sys.executable, "-c", "import harness.compiled.controller"], env=env, check=True, timeout=120)
    assert [p.name.startswith("numba-") for p in tmp_path.iterdir()] == [True]
    assert not stale.exists()


def test_the_long_bench_rows_batch_as_a_study_does_and_agree_bit_for_bit():
    """``bench --long``'s batched runs (a worker per core, each a one-thread batch) give
    the same numbers as one at a time: the per-variant kernels are independent of B."""
    from harness.bench.sweep import full_length
    from harness.sweeps import workers

    fl = full_length("paper-fig4", count=3, cores=2, duration=0.5)
    assert fl["bitwise"] and fl["variants"] == 3 and fl["cores"] == 2 and fl["rounds"] == 2
    assert fl["simulated_s"] == pytest.approx(1.5)
    assert min(fl["batched_s"], fl["single_s"], fl["pool_s"], fl["first_pool_s"]) > 0
    assert fl["start_method"] == workers.start_method()  # the pools a study uses


def test_engine_cpu_rate_times_the_physics_and_restores_the_loop():
    from harness.bench.sweep import engine_cpu_rate

    before = (BatchRun.step, CompiledBatchRun.step)
    s = override(load("paper-fig4"), "simulation.duration", 4.0)
    mujoco_engine.run_mujoco(s)  # kernels loaded
    rate, steps, share = engine_cpu_rate([s], nthread=1)
    assert (BatchRun.step, CompiledBatchRun.step) == before
    assert steps == 800 and rate > 0  # 200 periods of 4 steps
    short = engine_cpu_rate([override(s, "simulation.duration", 0.2)], nthread=1)[2]
    assert 0 < short < share < 1  # the start-up, the same for both, weighs more on the short run
    # a second variant that ends at once: the same physics as alone (the rest of the batch
    # steps through BatchRun.step, called from CompiledBatchRun.step), one more model to
    # start: a smaller share, if those steps count once (counted twice: 0.58 against 0.53)
    apart = engine_cpu_rate([override(s, "simulation.duration", 0.05), s], nthread=1)[2]
    assert 0 < apart < share


# --- the planar engines' plants and loops (harness.compiled.planar, planar_loop) ------------


def over(s, values: dict):
    """``s`` with each key path of ``values`` overridden."""
    for key, value in values.items():
        s = override(s, key, value)
    return s


def random_planar_car(rng, B, n):
    from harness.engines.car import PlanarCar, switch_speed

    def u(lo, hi):
        return rng.uniform(lo, hi, (B, n))

    wheelbase, share, friction, stiffness = u(0.8, 1.6), u(0.3, 0.7), u(0.3, 1.1), u(5.0, 25.0)
    mass, radius = u(40.0, 200.0), u(0.2, 0.35)
    return PlanarCar(wheelbase=wheelbase, front=share * wheelbase, rear=(1 - share) * wheelbase, mass=mass,
                     yaw_inertia=mass * u(0.1, 0.4), height=u(0.2, 0.5), effective_mass=mass * 1.05,
                     wheel_radius=radius, drive_damping=u(0.0, 2.0), friction=friction,
                     cornering_stiffness=stiffness, max_steer=u(0.4, 0.6), steer_rate=u(1.0, 3.0),
                     traction_force=0.5 * friction * mass * 9.81, kinematic_below=switch_speed(friction, stiffness))


@pytest.mark.parametrize("engine", ["bicycle", "single-track"])
def test_planar_kernel_equals_the_numpy_steps_on_every_branch(engine):
    """One period of ``Plant.step``, numpy against the kernel, from states that reach every
    branch: cars below and above the kinematic switch (in one variant), reversing, each
    axle's lateral force saturated and not, the steering at its limit pushed out and pulled
    back in, variants that take different numbers of RK4 steps."""
    from harness.engines import single_track as st
    from harness.engines.car import RK4_REACH, drive_acceleration
    from harness.engines.planar import PLANTS

    rng = np.random.default_rng(11)
    B, n, dt = 8, 4, 0.02
    car = random_planar_car(rng, B, n)
    plant = PLANTS[engine]
    start = np.zeros((B, n, 5))
    start[..., 0:2] = rng.uniform(-20, 20, (B, n, 2))
    start[..., 2] = rng.uniform(-np.pi, np.pi, (B, n))
    start[..., 3] = rng.choice([0.0, 0.02, 0.3, 0.6, 1.5, 3.0, -0.8, -2.0], (B, n))
    start[..., 4] = rng.uniform(-1.0, 1.0, (B, n))
    start[2, 0, 3] = 2.0
    x = plant.model.start(start, car)
    steer = x[..., plant.model.STEER]
    steer[:] = rng.uniform(-1, 1, (B, n)) * car.max_steer
    steer[0, 0], steer[1, 1] = car.max_steer[0, 0], -car.max_steer[1, 1]  # at the limit, pushed out below
    steer[3, 2], steer[4, 3] = car.max_steer[3, 2], -car.max_steer[4, 3]  # at the limit, pulled back in below
    if engine == "single-track":
        x[..., st.SLIP] = rng.uniform(-0.3, 0.3, (B, n))
    steer_to = steer + rng.uniform(-0.2, 0.2, (B, n))
    steer_to[0, 0], steer_to[1, 1] = car.max_steer[0, 0] + 0.1, -car.max_steer[1, 1] - 0.1
    steer_to[3, 2], steer_to[4, 3] = car.max_steer[3, 2] - 0.1, -car.max_steer[4, 3] + 0.1
    torque = rng.uniform(-80.0, 80.0, (B, n))
    car.height[2, 0], torque[2, 0] = 12.0, 500.0  # a car this tall lifts its front axle: grip_f < 0
    numpy_x, numpy_limited = plant.step(x, steer_to, torque, car, dt)
    kernel_x, kernel_limited = dataclasses.replace(plant, compiled=True).step(x, steer_to, torque, car, dt)
    close(kernel_x, numpy_x, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(kernel_limited, numpy_limited)
    assert np.isfinite(numpy_x).all() and numpy_limited.any() and not numpy_limited.all()
    assert_inactive_variants_stay(engine, x, steer_to, torque, car, dt)
    if engine == "single-track":  # the branches were reached
        u_a, _ = drive_acceleration(torque, x[..., st.SPEED], car)
        speed = np.abs(x[..., st.SPEED])
        counts = np.maximum(1, np.ceil(dt * st.stiffness(x, u_a, dt, car) / RK4_REACH))
        assert len(np.unique(counts)) > 2 and counts.max() > 4
        slow = speed < car.kinematic_below
        assert (slow.any(axis=1) & ~slow.all(axis=1)).any()
        assert (~slow & (x[..., st.SPEED] < 0)).any()
        held = st.hold(x, (steer_to - steer) / dt, u_a, car)
        alpha_f, alpha_r = st.slip_angles(x, car)
        front_sat = np.abs(held.stiff_f * alpha_f) > held.grip_f
        rear_sat = np.abs(held.stiff_r * alpha_r) > held.cap_r
        for saturated in (front_sat, rear_sat):
            assert (saturated & ~slow).any() and (~saturated & ~slow).any()
        assert held.grip_f[2, 0] < 0 and not slow[2, 0]


def assert_inactive_variants_stay(engine, x, steer_to, torque, car, dt):
    """``K.step`` moves the active variants only, and leaves their traction flags alone."""
    from harness.compiled import planar as K

    kind, moved, limited = K.KINDS[engine], x.copy(), np.zeros(x.shape[:2], dtype=bool)
    active = np.arange(len(x)) % 3 != 1
    K.step(kind, moved, K.pack_car(car), np.ascontiguousarray(np.stack([steer_to, torque], axis=-1)), dt, active,
           limited, np.empty(x.shape[:2] + (len(K.FIELDS[kind]),)))
    np.testing.assert_array_equal(moved[~active], x[~active])
    assert not limited[~active].any() and (moved[active] != x[active]).any()


@pytest.mark.parametrize("engine", ["bicycle", "single-track"])
def test_readout_kernels_equal_the_models(engine):
    """``observe``, ``lateral_slip`` and ``slip_ratio`` of every car against the model's own,
    on random states of random cars (reversing, slipping, steered both ways)."""
    from harness.compiled import planar as K
    from harness.engines.planar import PLANTS

    rng = np.random.default_rng(5)
    B, n = 5, 3
    car, model, kind = random_planar_car(rng, B, n), PLANTS[engine].model, K.KINDS[engine]
    x = rng.uniform(-3.0, 3.0, (B, n, model.DIM))
    packed, seen = K.pack_car(car), np.empty((B, n, 5))
    for b in range(B):
        for i in range(n):
            K.observe(kind, x[b, i], packed[b, i], seen[b, i])
    close(seen, model.observe(x, car))
    slips = [[K.lateral_slip(kind, x[b, i], packed[b, i]) for i in range(n)] for b in range(B)]
    close(np.array(slips), model.lateral_slip(x, car))
    close(np.full((B, n), K.slip_ratio(kind)), model.slip_ratio(x, car))


def assert_clamp_events_cover_the_logged_rises(run):
    """Each rise of a limit flag between two logged rows (or set at the first) had a clamp
    event at a period in between: per robot and limit, at least as many events."""
    kinds = {"at_torque_limit": "torque", "at_steer_limit": "steering angle", "at_rate_limit": "steering rate"}
    total = 0
    for column, what in kinds.items():
        on = run.columns[column] > 0.5  # (T, n)
        rises = on[0].astype(int) + (on[1:] & ~on[:-1]).sum(axis=0)
        for i, expected in enumerate(rises):
            events = [e for e in run.events if e.kind == "clamp" and e.robot == i
                      and e.message == f"robot {i}: {what} limit reached"]
            assert len(events) >= expected, (column, i)
            total += expected
    assert total > 0, "no limit was reached: nothing checked"


def planar_runs_both(variants, engine, monkeypatch):
    from harness.engines.planar import run_batch

    out = {}
    for flag in ("0", "1"):
        monkeypatch.setenv("LBCS_HARNESS_COMPILED", flag)
        out[flag] = run_batch(variants, engine)
    return out["0"], out["1"]


@pytest.mark.parametrize("engine", ["bicycle", "single-track"])
def test_planar_loop_equals_the_numpy_loop_on_the_whole_of_paper_fig4(engine, monkeypatch):
    """168 s: every waypoint switch (a call stopped at NEAR and resumed), the limits reached
    (each a call's end), the rows, and the ending at rest in the targets."""
    numpy_run, kernel_run = (runs[0] for runs in planar_runs_both([load("paper-fig4")], engine, monkeypatch))
    assert kernel_run.info["compiled"] and not numpy_run.info["compiled"]
    assert_runs_agree(numpy_run, kernel_run)
    assert_clamp_events_cover_the_logged_rises(kernel_run)
    assert all(r.reached_target for r in kernel_run.robots) and kernel_run.t[-1] < 300.0
    assert sum(e.kind == "waypoint" for e in kernel_run.events) > 3


# variants of one layout that differ in every way a batch allows: per-robot cars and
# speeds, gains, friction and torque, noise (each its own seed) and delay (each its own),
# the tyre, and durations; on single-track variants 3, 6 and 7 leave the domain (at 0.78,
# 0.66, 0.42 s; 1 and 4 did at 4.74 and 4.0 s in spins, before a car moving against its
# heading was written as reversing), on the bicycle variant 7 (0.46 s), beside the rest
UNLIKE = (
    {"robots[0].vehicle.wheelbase": 1.3, "robots[1].vehicle.max_steer": 0.7, "robots[2].vehicle.clearance": [0.45, 0.25],
     "robots[0].speed": 3.0, "robots[2].speed": 6.0},
    {"physics.sensor_noise": [0.02, 0.02, 0.01, 0.05, 0.02], "seed": 4, "physics.actuation_delay": 0.06},
    {"physics.sensor_noise": [0.05, 0.03, 0.02, 0.1, 0.05], "seed": 9, "physics.actuation_delay": 0.1},
    {"physics.friction": [0.4, 0.005, 0.0001], "physics.max_torque": 80.0},
    {"lbcs.gains.robots": 0.8, "lbcs.gains.convergence": [10.0, 20.0], "control.speed_kp": 6.0},
    {"physics.tyre.cornering_stiffness": 12.0, "simulation.duration": 3.01},
    {"physics.friction": [0.05, 0.005, 0.0001]},
    {"physics.max_torque": 400.0, "robots[1].speed": 8.0, "physics.friction": [0.15, 0.005, 0.0001]},
)


@pytest.mark.parametrize("engine", ["bicycle", "single-track"])
def test_planar_loop_equals_the_numpy_loop_on_a_batch_of_unlike_variants(engine, monkeypatch):
    """8 s of each ``UNLIKE`` variant in one batch: each variant's run equals numpy's,
    those that fail end alone (with numpy's reason, at its period) and the rest go on; a
    run ending between two logged instants (3.01 s: period 151) has its last row there."""
    base = override(load("paper-fig4"), "simulation.duration", 8.0)
    numpy_runs, kernel_runs = planar_runs_both([over(base, v) for v in UNLIKE], engine, monkeypatch)
    for a, b in zip(numpy_runs, kernel_runs, strict=True):
        assert_runs_agree(a, b)
    failed = [b for b, run in enumerate(kernel_runs) if run.failure is not None]
    assert failed == ([3, 6, 7] if engine == "single-track" else [7])
    assert all(kernel_runs[b].t[-1] < 5.0 for b in failed)
    assert kernel_runs[0].t[-1] == kernel_runs[2].t[-1] == pytest.approx(8.0)
    assert kernel_runs[5].t[-1] == pytest.approx(3.02, abs=1e-12)


def test_planar_loop_fails_a_variant_over_its_wall_time_beside_one_that_goes_on(monkeypatch):
    """A wall-time limit no run can keep ends its variant at the first check, t = 0, in
    both loops alike; the variant beside it, without a limit, runs its 2 s."""
    base = override(load("paper-fig4"), "simulation.duration", 2.0)
    late = override(base, "limits.wall_time", 1e-6)
    for engine in ("bicycle", "single-track"):
        numpy_runs, kernel_runs = planar_runs_both([base, late], engine, monkeypatch)
        for a, b in zip(numpy_runs, kernel_runs, strict=True):
            assert_runs_agree(a, b)
        assert kernel_runs[0].failure is None and kernel_runs[0].t[-1] == pytest.approx(2.0)
        assert kernel_runs[1].failure.startswith("timed out") and kernel_runs[1].t[-1] == 0.0


def test_planar_loop_reports_progress_when_the_numpy_loop_does(monkeypatch):
    """``progress(t)`` every ``PROGRESS_PERIODS`` periods, at the same instants."""
    from harness.engines.planar import run_batch

    s = override(load("paper-fig4"), "simulation.duration", 16.0)
    seen: dict[str, list[float]] = {"0": [], "1": []}
    for flag, times in seen.items():
        monkeypatch.setenv("LBCS_HARNESS_COMPILED", flag)
        run_batch([s], "single-track", progress=times.append)
    assert seen["1"] == seen["0"] == pytest.approx([5.0, 10.0, 15.0])


def test_bench_states_the_planar_kernels_cost_per_car():
    from harness.bench.rows import model_cost_rows

    rows = {r["name"]: r for r in model_cost_rows(load("paper-fig4"), number=3)}
    for label in ("KS", "ST"):
        for batch in (1, 8):
            row = rows[f"{label} model per car: compiled, {batch} x 3 cars in one RK4 step"]
            assert row["unit"] == "us" and row["note"] == "per right-hand side" and 0 < row["value"] < 1e4
