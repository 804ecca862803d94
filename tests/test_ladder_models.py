"""The planar models of the fidelity ladder (``bicycle``: KS, ``single-track``: ST with
saturating tyres) against the CommonRoad vehicle models and against hand formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.engines import bicycle, single_track
from harness.engines.car import PlanarCar, drive_acceleration
from lbcs.integrate import rk4
from lbcs.model import OMEGA, THETA, V, X, Y


def car(**over) -> PlanarCar:
    """Two variants of three robots, every car different (asymmetric axle loads)."""
    base = dict(
        wheelbase=[[1.6, 1.6, 2.0], [1.5, 1.6, 1.6]], front=[[0.7, 0.8, 1.1], [0.6, 0.9, 0.8]],
        mass=[[300.0, 288.0, 350.0], [250.0, 280.0, 320.0]], yaw_inertia=[[180.0, 176.0, 260.0], [150.0, 170.0, 200.0]],
        height=[[0.3, 0.3, 0.45], [0.25, 0.35, 0.3]], effective_mass=[[350.0, 345.0, 400.0], [300.0, 330.0, 380.0]],
        wheel_radius=[[0.3] * 3] * 2, drive_damping=[[1.0] * 3] * 2, friction=[[1.0, 0.5, 0.8], [1.0, 0.3, 0.6]],
        cornering_stiffness=[[20.0, 15.0, 25.0], [10.0, 20.0, 30.0]], max_steer=[[1.0472] * 3] * 2,
        steer_rate=[[2.0, 1.0, 2.0], [2.0, 2.0, 0.5]],
        kinematic_below=[[0.1] * 3] * 2,  # the package's switch to its kinematic model
    )
    base.update(over)
    arrays = {k: np.array(v, dtype=float) for k, v in base.items()}
    arrays["rear"] = arrays["wheelbase"] - arrays["front"]
    if "traction_force" not in arrays:  # mu m g l_f / L: the rear axle's static traction
        arrays["traction_force"] = arrays["friction"] * arrays["mass"] * 9.81 * arrays["front"] / arrays["wheelbase"]
    return PlanarCar(**arrays)


def one_car(front: float, friction: float) -> PlanarCar:
    """One car, L 1.6 m with its centre of mass ``front`` m behind the front axle, 300 kg,
    C_S 20, full lock 1 rad, on a floor of ``friction``."""
    return car(wheelbase=1.6, front=front, mass=300.0, yaw_inertia=180.0, height=0.3, effective_mass=350.0,
               wheel_radius=0.3, drive_damping=1.0, friction=friction, cornering_stiffness=20.0, max_steer=1.0,
               steer_rate=2.0, kinematic_below=0.1)


def inputs(seed: int, steps: int, shape, steer_scale: float, accel_scale: float, accel_offset: float = 0.0):
    """Piecewise constant inputs (one per 20 ms, the control period): steering rate, acceleration."""
    rng = np.random.default_rng(seed)
    u_delta = steer_scale * np.sin(np.linspace(0, 6, steps)[:, None, None] + rng.uniform(0, 6, shape))
    u_a = accel_offset + accel_scale * np.cos(np.linspace(0, 4, steps)[:, None, None] + rng.uniform(0, 6, shape))
    return u_delta, u_a


def integrate(f, x, u_delta, u_a, h=0.01, per_input=2):
    """RK4 with ``per_input`` steps of ``h`` per input; returns the states after each input."""
    out = []
    for ud, ua in zip(u_delta, u_a, strict=True):
        for _ in range(per_input):
            x = rk4(x, h, f(x, ud, ua), lambda y, ud=ud, ua=ua: f(y, ud, ua))[0]
        out.append(x)
    return np.array(out)


def package_trajectory(model, c, x0, u_delta, u_a):
    """The package's model, one car at a time, through the same RK4 and inputs."""
    from harness.engines.reference import package_parameters, package_rhs

    out = np.empty((len(u_delta),) + x0.shape)
    for index in np.ndindex(x0.shape[:-1]):
        p = package_parameters(c, index)
        traj = integrate(lambda y, ud, ua, p=p: package_rhs(model, y, ud, ua, p), x0[index],
                         u_delta[(slice(None),) + index], u_a[(slice(None),) + index])
        out[(slice(None),) + index] = traj
    return out


def test_bicycle_matches_the_package_ks():
    """3 s of varying steering rate and acceleration on six different cars, steering
    driven into its angle and rate limits (the rate input reaches 3 rad/s against limits
    of 0.5-2). The models compute the same formulas: agreement to round-off; 1e-6 is the
    bound asked of the project's versions."""
    pytest.importorskip("vehiclemodels")
    c = car()
    x0 = np.zeros((2, 3, bicycle.DIM))
    x0[..., bicycle.SPEED] = [[0.5, 3.0, 6.0], [1.0, -1.0, 2.0]]
    x0[..., bicycle.YAW] = [[0.0, 1.0, -2.0], [0.5, 3.0, 0.1]]
    u_delta, u_a = inputs(1, 150, (2, 3), 3.0, 2.0)
    ours = integrate(lambda y, ud, ua: bicycle.rhs(y, ud, ua, c), x0, u_delta, u_a)
    theirs = package_trajectory("ks", c, x0, u_delta, u_a)
    # the angle limit was reached (RK4 stages step past it by at most h * rate = 0.01 rad, as the package does)
    assert np.abs(ours[..., bicycle.STEER]).max() > 1.0472
    assert np.abs(ours - theirs).max() < 1e-6


def test_single_track_matches_the_package_st_in_the_linear_range():
    """3 s on six cars with small steering, so that every slip angle stays within the
    linear range |C_S alpha| < 1 where the saturating tyre is the package's linear one;
    then 1 s of six cars creeping at 0.05 m/s, below the package's switch to its
    kinematic model (0.1 m/s). Same formulas: round-off; the bound is 1e-6."""
    pytest.importorskip("vehiclemodels")
    c = car()
    x0 = np.zeros((2, 3, single_track.DIM))
    x0[..., single_track.SPEED] = [[1.0, 3.0, 6.0], [2.0, 4.0, 8.0]]
    x0[..., single_track.YAW] = [[0.0, 1.0, -2.0], [0.5, 3.0, 0.1]]
    # forward only (ST is for v > 0), gently: m u_a stays well inside the rear friction circle at mu 0.3
    u_delta, u_a = inputs(2, 150, (2, 3), 0.03, 0.3, accel_offset=0.3)
    ours = integrate(lambda y, ud, ua: single_track.rhs(y, ud, ua, c), x0, u_delta, u_a)
    theirs = package_trajectory("st", c, x0, u_delta, u_a)
    alpha = np.array(single_track.slip_angles(ours, c))
    assert (np.abs(c.cornering_stiffness * alpha) < 0.5).all()  # never near saturation
    assert np.abs(alpha).max() > 0.001  # but cornering
    assert np.abs(ours - theirs).max() < 1e-6

    x0[..., single_track.SPEED] = 0.05
    u_delta, u_a = inputs(3, 50, (2, 3), 1.0, 0.0)
    ours = integrate(lambda y, ud, ua: single_track.rhs(y, ud, ua, c), x0, u_delta, u_a)
    theirs = package_trajectory("st", c, x0, u_delta, u_a)
    assert np.abs(ours[..., single_track.SLIP]).max() > 0.01  # the kinematic slip angle moved
    assert np.abs(ours - theirs).max() < 1e-6


def test_single_track_steady_rear_slip_angle():
    """Steady cornering at 5 m/s with the front wheels at 0.02 rad on an asymmetric car
    (l_f 0.7, l_r 0.9 m), mu 0.8, C_S 20. With the same C_S front and rear the linear
    single-track model is neutral steer for any load split, so the yaw rate is
    v delta / L = 5 * 0.02 / 1.6 = 0.0625 rad/s, a_y = v psi' = 0.3125 m/s^2, and the rear
    slip angle (a_y / g) / (mu C_S) = 0.3125 / 9.81 / 16 = 1.99095e-3 rad. 8 s settle the
    lateral modes (time constants below 0.1 s) to far below the 1e-9 tolerance."""
    c = one_car(front=0.7, friction=0.8)
    x = np.zeros(single_track.DIM)
    x[single_track.SPEED], x[single_track.STEER] = 5.0, 0.02
    traj = integrate(lambda y, ud, ua: single_track.rhs(y, ud, ua, c), x, np.zeros(400), np.zeros(400), h=0.02,
                     per_input=1)
    x = traj[-1]
    assert x[single_track.YAW_RATE] == pytest.approx(0.0625, abs=1e-9)
    alpha_r = single_track.slip_angles(x, c)[1]
    assert alpha_r == pytest.approx(0.3125 / 9.81 / 16.0, abs=1e-9)


def test_single_track_saturates_at_mu_g():
    """Full lock at 6 m/s, mu 0.5: the lateral forces stop at mu F_z, so the steady lateral
    acceleration v psi' cannot pass mu g = 4.905 m/s^2 (the kinematic car would turn at
    6 tan(1) / 1.6 = 5.84 rad/s, 35 m/s^2); it settles within 2 % below mu g (the
    front saturates, the rear holds its share)."""
    c = one_car(front=0.8, friction=0.5)
    x = np.zeros(single_track.DIM)
    x[single_track.SPEED], x[single_track.STEER] = 6.0, 1.0
    traj = integrate(lambda y, ud, ua: single_track.rhs(y, ud, ua, c), x, np.zeros(150), np.zeros(150), h=0.02,
                     per_input=1)
    a_y = traj[-1, single_track.SPEED] * traj[-1, single_track.YAW_RATE]
    assert 0.98 * 0.5 * 9.81 < a_y <= 0.5 * 9.81 + 1e-9


def test_single_track_reversing_is_stable():
    """Backing at 2 m/s with 0.05 rad of steering: the slip settles (the package's slip
    angles would make it grow at mu g C_S / |v| ~ 100 /s) and the car turns like the
    kinematic one reversing, psi' = v delta / L = -2 * 0.05 / 1.6 = -0.0625 rad/s."""
    c = car(wheelbase=1.6, front=0.8, mass=300.0, yaw_inertia=180.0, height=0.3, effective_mass=350.0,
            wheel_radius=0.3, drive_damping=1.0, friction=1.0, cornering_stiffness=20.0, max_steer=1.0,
            steer_rate=2.0, kinematic_below=0.1)
    x = np.zeros(single_track.DIM)
    x[single_track.SPEED], x[single_track.STEER] = -2.0, 0.05
    traj = integrate(lambda y, ud, ua: single_track.rhs(y, ud, ua, c), x, np.zeros(250), np.zeros(250), h=0.02,
                     per_input=1)
    assert np.abs(traj[:, single_track.SLIP]).max() < 0.05
    assert traj[-1, single_track.YAW_RATE] == pytest.approx(-0.0625, rel=1e-6)


def _single_track_rates(x, u_a, c):
    """The single track's dx/dt at one car's state ``x`` under acceleration ``u_a``, numpy
    and the compiled kernel."""
    from harness.compiled import planar as kernels

    held = single_track.hold(x, 0.0, u_a, c)
    p = kernels.pack(kernels.SINGLE_TRACK, held, c)
    out = np.empty(single_track.DIM)
    kernels._flow(kernels.SINGLE_TRACK, np.ascontiguousarray(x, dtype=float), p, out)
    return single_track.flow(x, held, c), out


@pytest.mark.parametrize("beta", [math.pi, -math.pi, 3.0 * math.pi])
def test_single_track_moving_against_its_heading_brakes_under_forward_drive(beta):
    """Rolling straight backwards written as v = +3 m/s, beta = pi (the form a spin leaves):
    a forward drive of 1 m/s^2 slows it, v' = -1 (by hand: the velocity is -3 m/s along
    the heading, the force +1 m/s^2 along it), not +1; x' = v cos(psi + beta) = -3 at
    psi = 0. Before the car was written as reversing, v' was +1: braking sped it up."""
    c = one_car(0.8, 1.0)
    x = np.zeros(single_track.DIM)
    x[single_track.SPEED], x[single_track.SLIP] = 3.0, beta
    for rates in _single_track_rates(x, 1.0, c):
        assert rates[single_track.SPEED] == pytest.approx(-1.0)
        assert rates[single_track.X_C] == pytest.approx(-3.0)
        assert rates[single_track.SLIP] == pytest.approx(0.0, abs=1e-9)


def test_single_track_against_its_heading_is_the_same_car_reversing():
    """(v, beta) = (3, pi - 0.1) and (-3, -0.1) are one velocity: the same rates, the
    speed's with the opposite sign, on numpy and the kernel (rear slip by hand:
    alpha_r = -s beta + l_r psi' / |v| = -(-1)(-0.1) + 0.8 * 0.5 / 3 = 0.0333)."""
    c = one_car(0.8, 1.0)
    a, b = np.zeros(single_track.DIM), np.zeros(single_track.DIM)
    a[single_track.SPEED], a[single_track.SLIP] = 3.0, math.pi - 0.1
    b[single_track.SPEED], b[single_track.SLIP] = -3.0, -0.1
    for x in (a, b):
        x[single_track.STEER], x[single_track.YAW_RATE] = 0.2, 0.5
    assert single_track.slip_angles(b, c)[1] == pytest.approx(-0.1 + 0.8 * 0.5 / 3.0)
    (ra, ka), (rb, kb) = _single_track_rates(a, 0.7, c), _single_track_rates(b, 0.7, c)
    sign = np.ones(single_track.DIM)
    sign[single_track.SPEED] = -1.0
    np.testing.assert_allclose(ra, sign * rb, atol=1e-12)
    np.testing.assert_allclose(ka, ra, atol=1e-12)
    np.testing.assert_allclose(kb, rb, atol=1e-12)


@pytest.mark.parametrize("compiled", [False, True])
def test_single_track_against_its_heading_is_damped_as_the_wheels_roll(compiled):
    """Rolling straight backwards at 3 m/s written as v = +3, beta = pi, no torque: the
    drive's damping acts on the wheels' speed along the heading, -3 m/s, so it slows the
    car: force 2 (0 - 1.0 * (-3) / 0.3) / 0.3 = 66.67 N forwards, against the motion, and
    after one 20 ms period v = 3 - 66.67 / m_eff * 0.02 (by hand; no lateral force with the
    wheels straight). Taken at the stored +3 the damping sped the car up."""
    import dataclasses

    from harness.engines.planar import PLANTS

    c = car()
    plant = dataclasses.replace(PLANTS["single-track"], compiled=compiled)
    x = np.zeros((2, 3, single_track.DIM))
    x[..., single_track.SPEED], x[..., single_track.SLIP] = 3.0, math.pi
    after, _ = plant.step(x, np.zeros((2, 3)), np.zeros((2, 3)), c, 0.02)
    expected = 3.0 - 2.0 * (1.0 * 3.0 / 0.3) / 0.3 / c.effective_mass * 0.02
    np.testing.assert_allclose(after[..., single_track.SPEED], expected, rtol=0, atol=1e-12)
    assert expected[0, 0] == pytest.approx(2.996190476, abs=1e-9)


def test_bicycle_straight_is_the_kinematic_model():
    """Wheels straight: the reference point moves as model (1) with omega = 0, heading
    fixed, speed integrating the acceleration (v = 1 + 0.5 t over 2 s: 1 * 2 + 0.25 * 4
    = 3 m along the heading 0.3 rad)."""
    c = car()
    state = np.zeros((2, 3, 5))
    state[..., X], state[..., Y], state[..., THETA], state[..., V] = 10.0, 20.0, 0.3, 1.0
    x = bicycle.start(state, c)
    traj = integrate(lambda y, ud, ua: bicycle.rhs(y, ud, ua, c), x, np.zeros((100, 2, 3)), np.full((100, 2, 3), 0.5))
    end = bicycle.observe(traj[-1], c)
    np.testing.assert_allclose(end[..., X], 10.0 + 3.0 * math.cos(0.3), atol=1e-12)
    np.testing.assert_allclose(end[..., Y], 20.0 + 3.0 * math.sin(0.3), atol=1e-12)
    np.testing.assert_allclose(end[..., THETA], 0.3, atol=0)
    np.testing.assert_allclose(end[..., OMEGA], 0.0, atol=0)


def test_bicycle_full_lock_radius_of_the_rear_axle():
    """At full lock phi = 1.0472 rad the rear-axle midpoint runs on a circle of radius
    L / tan(phi) = 1.6 / 1.732060 = 0.923755 m (L = 1.6; 1.5 m gives 0.866020 m), and
    the yaw rate is |v| tan(phi) / L, the largest the car can turn at its speed."""
    c = car()
    x = np.zeros((2, 3, bicycle.DIM))
    x[..., bicycle.STEER], x[..., bicycle.SPEED] = 1.0472, 1.5
    traj = integrate(lambda y, ud, ua: bicycle.rhs(y, ud, ua, c), x, np.zeros((300, 2, 3)), np.zeros((300, 2, 3)))
    radius = {1.6: 0.923755, 1.5: 0.866020, 2.0: 1.154694}
    expected = np.vectorize(radius.get)(c.wheelbase)
    centre = np.stack([np.zeros((2, 3)), expected], axis=-1)  # left of the start, heading +x
    d = np.linalg.norm(traj[..., :2] - centre, axis=-1)
    assert np.abs(d - expected).max() < 2e-6  # the table's six digits
    yaw_rate = bicycle.observe(traj, c)[..., OMEGA]
    # 1.5 * 1.732060 / L: 1.623806 (L = 1.6), 1.732060 (1.5), 1.299045 (2.0)
    expected_rate = np.vectorize({1.6: 1.623806, 1.5: 1.732060, 2.0: 1.299045}.get)(c.wheelbase)
    np.testing.assert_allclose(yaw_rate, np.broadcast_to(expected_rate, yaw_rate.shape), rtol=1e-6)


def test_drive_acceleration_through_effective_mass_and_traction():
    """200 N m on each rear wheel of r = 0.3 m at rest: F = 2 * 200 / 0.3 = 1333.3 N, above
    the rear axle's traction mu m g l_f / L = 1 * 300 * 9.81 * 0.7 / 1.6 = 1287.5625 N, so
    a = 1287.5625 / m_eff = 1287.5625 / 350 = 3.67875 m/s^2; at mu 0.5 half of that. 50 N m
    at 3 m/s: F = 2 (50 - 1 * 3 / 0.3) / 0.3 = 266.67 N (drive damping 1 N m s/rad at the
    wheel speed 10 rad/s), a = 0.761905 m/s^2, not limited."""
    c = car(wheelbase=1.6, front=0.7, mass=300.0, yaw_inertia=180.0, height=0.3, effective_mass=350.0,
            wheel_radius=0.3, drive_damping=1.0, friction=[[1.0, 0.5, 1.0]], cornering_stiffness=20.0,
            max_steer=1.0, steer_rate=2.0, kinematic_below=0.1, traction_force=[[1287.5625, 643.78125, 1287.5625]])
    a, limited = drive_acceleration(np.array([[200.0, 200.0, 50.0]]), np.array([[0.0, 0.0, 3.0]]), c)
    np.testing.assert_allclose(a, [[3.67875, 1.839375, 0.761905]], rtol=1e-5)
    assert limited.tolist() == [[True, True, False]]


def _lateral_acceleration_peak(rhs, x, seconds: float = 2.0, h: float = 0.001) -> float:
    """The largest v (psi' + beta') (m/s^2, the acceleration normal to the path) over
    ``seconds`` of RK4 from ``x`` with the steering held and no drive: states in the
    package's order (x, y, delta, v, psi, psi', beta, ...)."""
    peak = -math.inf
    for _ in range(round(seconds / h)):
        x = rk4(x, h, rhs(x), rhs)[0]
        peak = max(peak, x[3] * (x[5] + rhs(x)[6]))
    return peak


@pytest.mark.parametrize(("speed", "steer", "std_within"), [(15.0, 0.15, 0.03), (20.0, 0.3, 0.10)])
def test_single_track_saturation_against_the_package_drift_model(speed, steer, std_within):
    """Where saturation matters, the package's drift model STD (Pacejka tyres, wheel spin
    states) is the reference: its own car (parameters_vehicle2: mu = p_dy1 = 1.0489,
    C_S = -p_ky1 / p_dy1 = 20.9) from a steady straight run at ``speed`` with the front
    wheels suddenly at ``steer`` rad, far past the linear range (a kinematic car would
    need v^2 tan(delta) / L = 13.3 and 40 m/s^2 against mu g = 10.29). Ours saturates at
    exactly mu g (its force is mu F_z sat(C_S alpha)); STD's peak lies just below mu g
    near the peak slip (measured 1.4 % at 15 m/s, 0.15 rad: bound 3 %) and further below
    past it, where the Pacejka curve falls off (6.5 % at 20 m/s, 0.3 rad: bound 10 %)."""
    pytest.importorskip("vehiclemodels")
    from vehiclemodels.init_std import init_std
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
    from vehiclemodels.vehicle_dynamics_std import vehicle_dynamics_std

    p = parameters_vehicle2()
    mu, c_s = p.tire.p_dy1, -p.tire.p_ky1 / p.tire.p_dy1
    c = car(wheelbase=p.a + p.b, front=p.a, mass=p.m, yaw_inertia=p.I_z, height=p.h_s, effective_mass=p.m,
            wheel_radius=p.R_w, drive_damping=0.0, friction=mu, cornering_stiffness=c_s, max_steer=p.steering.max,
            steer_rate=p.steering.v_max, kinematic_below=0.1)
    x = np.zeros(single_track.DIM)
    x[single_track.SPEED], x[single_track.STEER] = speed, steer
    ours = _lateral_acceleration_peak(lambda y: single_track.rhs(y, 0.0, 0.0, c), x)
    std = _lateral_acceleration_peak(lambda y: np.array(vehicle_dynamics_std(list(y), [0.0, 0.0], p)),
                                     np.array(init_std([0.0, 0.0, steer, speed, 0.0, 0.0, 0.0], p), dtype=float))
    mu_g = mu * 9.81
    assert ours == pytest.approx(mu_g, rel=1e-6)  # saturated: both axles at mu F_z
    assert (1.0 - std_within) * mu_g < std <= mu_g * (1.0 + 1e-3)


def test_planar_car_of_a_batch_equals_each_variant_s_own():
    """``planar_car`` compiles a model only where a variant's car bodies differ from one
    before it: variants that differ in torque, friction, noise share the mass properties,
    and those that differ in a car's size, density or start pose get their own, exactly as
    each variant alone gets them."""
    import dataclasses

    from harness.engines.car import planar_car
    from harness.scenario import load, override

    base = load("paper-fig4")
    variants = [base, override(base, "physics.max_torque", 150.0), override(base, "physics.friction[0]", 0.5),
                override(base, "robots[1].vehicle.wheelbase", 1.3), override(base, "physics.chassis_density", 150.0),
                override(base, "robots[2].heading", 0.5), override(base, "robots[0].start", [12.0, 15.0])]
    together = planar_car(variants)
    for b, v in enumerate(variants):
        alone = planar_car([v])
        for f in dataclasses.fields(together):
            np.testing.assert_array_equal(getattr(together, f.name)[b], getattr(alone, f.name)[0], err_msg=f.name)
    assert together.mass[3, 1] != together.mass[0, 1] and together.mass[4, 0] != together.mass[0, 0]
    # a start heading moves the yaw inertia by 1e-13 (the rotation into the car frame): the
    # pose belongs to what a car is built from
    assert together.yaw_inertia[5, 2] != together.yaw_inertia[0, 2]
