"""Reference trajectories: filter (5.4), trapezoid (docs/theory.md §5.2), setpoints (6.5)-(6.9)."""

import math

import numpy as np
import pytest
from scipy import signal

from impedance_pbd import InputError
from impedance_pbd.control._steady_state import steady_state_directional
from impedance_pbd.trajectory import (
    ReferenceTrajectory,
    constrained_setpoint,
    filter_state_matrices,
    point_to_point,
    trapezoid,
    trapezoid_duration,
    trapezoid_waypoints,
)

DT = 1e-3  # docs/theory.md §0: T_s = 1 ms


def four_lag_step(tau, w):
    """Step response of (w/(s+w))^4 = (5.4) with zeta = 1 and its derivatives."""
    x = w * np.clip(tau, 0.0, None)
    e = np.exp(-x)
    pos = 1.0 - e * (1.0 + x + x**2 / 2 + x**3 / 6)
    vel = w * e * x**3 / 6
    acc = w**2 * e * (x**2 / 2 - x**3 / 6)
    return pos, vel, acc


# ---------------------------------------------------------------------------
# point-to-point filter (5.4)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("t_step", [0.25, 0.2503721], ids=["on-grid", "between-samples"])
def test_filter_step_response_is_four_cascaded_lags(t_step):
    # thesis (5.4) with zeta = 1: inverse Laplace of (w^2/(s+w)^2)^2 / s
    w = 4.0  # Fig. 5.10
    t = np.arange(4001) * DT
    ref = point_to_point(t, [t_step], [[0.3]], [0.0], omega_n=w, zeta=1.0)
    pos, vel, acc = four_lag_step(t - t_step, w)
    np.testing.assert_allclose(ref.position[:, 0], 0.3 * pos, rtol=0, atol=1e-13)
    np.testing.assert_allclose(ref.velocity[:, 0], 0.3 * vel, rtol=0, atol=1e-13)
    np.testing.assert_allclose(ref.acceleration[:, 0], 0.3 * acc, rtol=0, atol=1e-12)


def test_filter_matches_transfer_function_for_other_damping():
    # (5.4) as a transfer function (omega_n^2)^2 / (s^2 + 2 zeta omega_n s + omega_n^2)^2
    w, zeta = 6.0, 0.55
    den2 = np.array([1.0, 2 * zeta * w, w * w])
    sys = signal.lti([w**4], np.polymul(den2, den2))
    t = np.arange(3001) * DT
    _, y_tf = signal.step(sys, T=t)
    ref = point_to_point(t, [0.0], [[1.0]], [0.0], omega_n=w, zeta=zeta)
    np.testing.assert_allclose(ref.position[:, 0], y_tf, rtol=0, atol=1e-9)
    # and the state-space pair has that transfer function
    A, B = filter_state_matrices(w, zeta)
    num, den = signal.ss2tf(A, B[:, None], np.array([[0.0, 0, 1, 0]]), np.zeros((1, 1)))
    np.testing.assert_allclose(den, np.polymul(den2, den2), rtol=1e-12)
    np.testing.assert_allclose(num[0][-1], w**4, rtol=1e-12)


def test_filter_velocity_and_acceleration_are_derivatives():
    # docs/theory.md §5.1: xd = y2d and xdd = wn^2 (y1 - y2) - 2 zeta wn y2d are the exact
    # derivatives
    t = np.arange(6001) * DT
    ref = point_to_point(t, [0.5, 2.5, 4.0], [[0.2, -0.1], [-0.3, 0.4], [0.0, 0.0]],
                         [0.1, 0.0], omega_n=5.0, zeta=0.8)
    dpos = np.gradient(ref.position, DT, axis=0)
    dvel = np.gradient(ref.velocity, DT, axis=0)
    # central differences are O(dt^2) accurate where the signal is smooth; the 4th derivative
    # of the output jumps at each step (relative degree 4), so skip 2 samples around steps
    keep = np.ones(t.size, dtype=bool)
    keep[[0, -1]] = False
    for ts in (0.5, 2.5, 4.0):
        keep[np.abs(t - ts) <= 2.5 * DT] = False
    assert np.abs(ref.velocity).max() > 0.1 and np.abs(ref.acceleration).max() > 1.0
    np.testing.assert_allclose(dpos[keep], ref.velocity[keep], rtol=0, atol=3e-5)
    np.testing.assert_allclose(dvel[keep], ref.acceleration[keep], rtol=0, atol=1e-3)


def test_filter_has_unit_dc_gain_and_starts_at_rest():
    t = np.arange(20001) * DT
    targets = np.array([[0.4, -0.2, 1.0]])
    ref = point_to_point(t, [1.0], targets, [0.1, 0.1, 0.1], omega_n=4.0)
    np.testing.assert_allclose(ref.position[0], [0.1, 0.1, 0.1], rtol=0, atol=0)
    np.testing.assert_array_equal(ref.velocity[0], 0.0)
    np.testing.assert_allclose(ref.position[t <= 1.0], np.tile([0.1, 0.1, 0.1], (1001, 1)),
                               atol=1e-15)
    np.testing.assert_allclose(ref.position[-1], targets[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.velocity[-1], 0.0, atol=1e-12)
    assert ref.position.shape == ref.velocity.shape == ref.acceleration.shape == (20001, 3)


def test_filter_is_linear_in_its_steps():
    # the response to a step sequence is the sum of the single-step responses (linearity)
    t = np.arange(5001) * DT
    times = [0.3, 1.7004, 3.2]
    values = [0.5, -0.2, 0.1]
    ref = point_to_point(t, times, np.array(values)[:, None], [0.0], omega_n=4.0)
    total = np.zeros_like(t)
    previous = 0.0
    for ts, v in zip(times, values, strict=True):
        total += (v - previous) * four_lag_step(t - ts, 4.0)[0]
        previous = v
    np.testing.assert_allclose(ref.position[:, 0], total, atol=1e-13)


def test_filter_steps_at_or_before_the_first_sample_act_from_it():
    t = 2.0 + np.arange(1001) * DT
    a = point_to_point(t, [1.0, 2.0], [[9.0], [1.0]], [0.0])
    b = point_to_point(t, [2.0], [[1.0]], [0.0])
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_allclose(a.position[:, 0], four_lag_step(t - 2.0, 4.0)[0], atol=1e-13)


def test_filter_is_deterministic_and_accepts_one_dimensional_values():
    t = np.arange(1000) * DT
    a = point_to_point(t, [0.1, 0.5], [1.0, 2.0], [0.0])
    b = point_to_point(t, [0.1, 0.5], [[1.0], [2.0]], 0.0)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.acceleration, b.acceleration)
    c = point_to_point(t, [], np.zeros((0, 2)), [1.0, 2.0])  # no steps: constant
    np.testing.assert_array_equal(c.position, np.tile([1.0, 2.0], (1000, 1)))


def test_filter_input_validation():
    t = np.arange(100) * DT
    with pytest.raises(InputError, match="uniform"):
        point_to_point(np.r_[t, 0.2], [0.0], [[1.0]], [0.0])
    with pytest.raises(InputError, match="increasing"):
        point_to_point(t[::-1], [0.0], [[1.0]], [0.0])
    with pytest.raises(InputError, match="step_values"):
        point_to_point(t, [0.0, 0.1], [[1.0, 2.0]], [0.0])
    with pytest.raises(InputError, match="step_times"):
        point_to_point(t, [0.1, 0.0], [[1.0], [2.0]], [0.0])
    with pytest.raises(InputError, match="omega_n"):
        point_to_point(t, [0.0], [[1.0]], [0.0], omega_n=0.0)
    with pytest.raises(InputError, match="zeta"):
        point_to_point(t, [0.0], [[1.0]], [0.0], zeta=-1.0)
    with pytest.raises(InputError, match="finite"):
        point_to_point(t, [0.0], [[np.nan]], [0.0])


def test_reference_trajectory_is_immutable_and_checked():
    ref = point_to_point(np.arange(10) * DT, [0.0], [[1.0]], [0.0])
    with pytest.raises(ValueError):
        ref.position[0, 0] = 1.0
    assert (ref.n_samples, ref.n_dims) == (10, 1)
    with pytest.raises(InputError, match="velocity"):
        ReferenceTrajectory(t=np.arange(3.0), position=np.zeros((3, 2)),
                            velocity=np.zeros((3, 1)), acceleration=np.zeros((3, 2)))


# ---------------------------------------------------------------------------
# trapezoid (docs/theory.md §5.2)
# ---------------------------------------------------------------------------


def test_trapezoid_long_move_peak_values_and_duration():
    D, v, a = 0.8, 0.5, 2.0  # D >= v^2/a: cruise phase exists
    t_f = D / v + v / a  # docs/theory.md §5.2 NOTE
    assert trapezoid_duration(D, v, a) == pytest.approx(t_f, rel=1e-15)
    t = np.arange(4001) * DT
    ref = trapezoid(t, [0.1], [0.1 + D], v, a, t_start=0.5)
    assert np.max(ref.velocity) == pytest.approx(v, rel=1e-12)
    assert np.max(np.abs(ref.acceleration)) == pytest.approx(a, rel=1e-12)
    moving = (t >= 0.5) & (t < 0.5 + t_f)
    assert np.all(ref.position[t < 0.5] == 0.1)
    assert np.all(ref.position[t >= 0.5 + t_f] == 0.1 + D)
    assert np.all(ref.position[moving] < 0.1 + D)
    assert np.all(ref.velocity[~moving] == 0.0)
    # constant-velocity time: t_f - 2 v/a
    cruise = np.isclose(ref.velocity[:, 0], v, rtol=0, atol=1e-12)
    assert cruise.sum() * DT == pytest.approx(t_f - 2 * v / a, abs=2 * DT)


def test_trapezoid_short_move_is_triangular():
    D, v, a = 0.05, 0.5, 2.0  # D < v^2/a
    t_f = 2 * math.sqrt(D / a)
    assert trapezoid_duration(D, v, a) == pytest.approx(t_f, rel=1e-15)
    t = np.arange(4001) * 1e-4
    ref = trapezoid(t, [0.0], [-D], v, a)
    assert np.min(ref.velocity) == pytest.approx(-math.sqrt(D * a), rel=1e-3)
    assert np.max(np.abs(ref.velocity)) < v
    assert ref.position[-1, 0] == -D


def test_trapezoid_derivatives_are_consistent():
    t = np.arange(3001) * DT
    ref = trapezoid(t, [0.0, 1.0], [0.6, 0.2], 0.4, 1.5, t_start=0.2)
    dpos = np.gradient(ref.position, DT, axis=0)
    np.testing.assert_allclose(dpos[1:-1], ref.velocity[1:-1], atol=1.5 * 1.5 * DT)
    # integrating the velocity (trapezoidal rule) gives the position
    integral = ref.position[0] + np.concatenate(
        [np.zeros((1, 2)), np.cumsum(0.5 * (ref.velocity[1:] + ref.velocity[:-1]) * DT, axis=0)])
    np.testing.assert_allclose(integral, ref.position, atol=1e-6)


def test_trapezoid_multi_axis_moves_on_a_straight_line():
    t = np.arange(3001) * DT
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([0.3, -0.4, 0.0])
    ref = trapezoid(t, start, goal, 0.2, 1.0)
    # collinear: (p - start) x (goal - start) = 0
    np.testing.assert_allclose(np.cross(ref.position - start, goal - start), 0.0, atol=1e-15)
    assert np.max(np.linalg.norm(ref.velocity, axis=1)) == pytest.approx(0.2, rel=1e-12)
    # per-axis limits: each coordinate stays within its own limit, the binding one reaches it
    ref2 = trapezoid(t, start, goal, [0.1, 0.5, 0.5], [1.0, 1.0, 1.0])
    vmax = np.max(np.abs(ref2.velocity), axis=0)
    assert vmax[0] == pytest.approx(0.1, rel=1e-12)
    assert vmax[1] < 0.5 and vmax[2] == 0.0
    assert np.max(np.abs(ref2.acceleration), axis=0)[1] <= 1.0 + 1e-12


def test_trapezoid_waypoints_back_and_forth():
    # Fig. 6.16: a move and its return, repeated
    q0, q1 = np.array([0.0, 0.2]), np.array([0.5, -0.1])
    v, a, dwell = 0.4, 1.0, 0.3
    T1 = trapezoid_duration(np.linalg.norm(q1 - q0), v, a)
    t = np.arange(int((4 * T1 + 3 * dwell + 1.0) / DT)) * DT
    ref = trapezoid_waypoints(t, [q0, q1, q0, q1, q0], v, a, t_start=0.5, dwell=dwell)
    ends = 0.5 + np.arange(1, 5) * T1 + np.arange(0, 4) * dwell
    for k, te in enumerate(ends):
        i = int(np.searchsorted(t, te + 1e-9))
        np.testing.assert_allclose(ref.position[i], q1 if k % 2 == 0 else q0, atol=1e-12)
    np.testing.assert_allclose(ref.position[-1], q0, atol=1e-12)
    # the first move equals a single trapezoid
    single = trapezoid(t, q0, q1, v, a, t_start=0.5)
    first = t < ends[0]
    np.testing.assert_array_equal(ref.position[first], single.position[first])
    # dwell: at rest between moves
    rest = (t > ends[0] + 1e-9) & (t < ends[0] + dwell - 1e-9)
    assert np.all(ref.velocity[rest] == 0.0)


def test_trapezoid_validation_and_zero_move():
    t = np.arange(10) * DT
    ref = trapezoid(t, [1.0, 2.0], [1.0, 2.0], 1.0, 1.0)
    np.testing.assert_array_equal(ref.position, np.tile([1.0, 2.0], (10, 1)))
    with pytest.raises(InputError, match="v_max"):
        trapezoid(t, [0.0], [1.0], 0.0, 1.0)
    with pytest.raises(InputError, match="a_max"):
        trapezoid(t, [0.0, 0.0], [1.0, 1.0], 1.0, [1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="goal"):
        trapezoid(t, [0.0], [1.0, 1.0], 1.0, 1.0)
    with pytest.raises(InputError, match="distance"):
        trapezoid_duration(-1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="waypoints"):
        trapezoid_waypoints(t, [0.0, 1.0], 1.0, 1.0)


# ---------------------------------------------------------------------------
# constrained setpoint design (6.5)-(6.9)
# ---------------------------------------------------------------------------


def random_unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_setpoint_inverts_the_steady_state_exactly():
    # inverse of (6.7)/(4.51) with friction neglected: f_eq = desired force, tangential x_eq = x_des
    rng = np.random.default_rng(31)
    n_s = 50
    normal = random_unit(rng, n_s)
    x_E = rng.normal(scale=0.3, size=(n_s, 3))
    x_des = rng.normal(scale=0.3, size=(n_s, 3))
    f_des = rng.uniform(0.5, 20.0, size=n_s)
    k_E = rng.uniform(1e3, 1e6, size=n_s)
    k_f = rng.uniform(50.0, 500.0, size=n_s)
    x_ref = constrained_setpoint(x_des, f_des, normal, x_E, k_f, k_E=k_E)
    assert x_ref.shape == (n_s, 3)
    x_eq, f_eq = steady_state_directional(x_ref, x_E, normal, k_E, k_f, k_p=3000.0)
    np.testing.assert_allclose(f_eq, -f_des[:, None] * normal, rtol=0, atol=1e-10)
    P_t = np.eye(3) - normal[:, :, None] * normal[:, None, :]
    np.testing.assert_allclose(np.einsum("nij,nj->ni", P_t, x_eq),
                               np.einsum("nij,nj->ni", P_t, x_des), atol=1e-14)


def test_setpoint_stiff_environment_approximation():
    # (6.8)-(6.9): x_ref = x_E + f/k_f along n; the realised force is f k_E/(k_E + k_f)
    normal = np.array([0.0, 1.0, 0.0])  # docs/theory.md §1.3: simulation surface normal along Y0
    x_E = np.array([0.2, 0.35, -0.1])
    x_des = np.array([0.5, 0.9, 0.2])
    x_ref = constrained_setpoint(x_des, 10.0, normal, x_E, k_f=100.0)
    np.testing.assert_allclose(x_ref, [0.5, 0.35 - 0.1, 0.2], atol=1e-15)  # 0.1 m through
    _, f_eq = steady_state_directional(x_ref, x_E, normal, k_E=1e5, k_f=100.0, k_p=2000.0)
    # docs/theory.md §4.5: k_f = 100 N/m, 0.1 m through the surface, k_E = 1e5 N/m: 9.99001 N
    assert -f_eq[1] == pytest.approx(9.99001, abs=5e-6)
    assert -f_eq[1] == pytest.approx(10.0 * 1e5 / (1e5 + 100.0), rel=1e-14)
    # a rigid surface (k_E = inf) in the exact design gives the approximation
    np.testing.assert_allclose(constrained_setpoint(x_des, 10.0, normal, x_E, 100.0, k_E=np.inf),
                               x_ref, atol=1e-15)


def test_setpoint_broadcasts_and_normalises():
    rng = np.random.default_rng(32)
    x_des = rng.normal(size=(7, 3))
    a = constrained_setpoint(x_des, 5.0, [0.0, 0.0, 2.0], [0.0, 0.0, -0.4566], 200.0)
    b = np.array([constrained_setpoint(x, 5.0, [0.0, 0.0, 1.0], [0.0, 0.0, -0.4566], 200.0)
                  for x in x_des])
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a[:, 2], -0.4566 - 5.0 / 200.0, atol=1e-15)
    np.testing.assert_array_equal(a[:, :2], x_des[:, :2])
    with pytest.raises(InputError, match="normal"):
        constrained_setpoint(x_des, 5.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 200.0)
    with pytest.raises(InputError, match="k_f"):
        constrained_setpoint(x_des, 5.0, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], -1.0)
    with pytest.raises(InputError, match="broadcast"):
        constrained_setpoint(x_des, np.ones(3), [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 1.0)
