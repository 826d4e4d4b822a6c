"""Contact models (docs/theory.md §1): Kelvin-Voigt (3.3), Hunt-Crossley (3.4), planes, friction."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from impedance_pbd import InputError
from impedance_pbd.contact import (
    CoulombFriction,
    Environment,
    HuntCrossley,
    KelvinVoigt,
    Plane,
)
from impedance_pbd.contact._kernels import contact_force
from impedance_pbd.simulation import dormand_prince_step

finite = st.floats(-1.0, 1.0, allow_nan=False)


def test_kelvin_voigt_is_3_3_inside_and_zero_outside():
    # thesis (3.3): f = K x + B xdot for x >= 0, 0 for x < 0
    kv = KelvinVoigt(5e4, 25.0, unilateral=False)
    assert kv.normal_force(0.002, 0.01) == pytest.approx(5e4 * 0.002 + 25 * 0.01)
    assert kv.normal_force(-0.002, 0.5) == 0.0
    # as printed it can pull (docs/theory.md §1.1) ...
    assert kv.normal_force(1e-5, -1.0) < 0.0
    # ... the default unilateral law never does
    assert KelvinVoigt(5e4, 25.0).normal_force(1e-5, -1.0) == 0.0


@settings(max_examples=200, deadline=None)
@given(d=st.floats(-0.01, 0.01), dd=st.floats(-5, 5), k=st.floats(0, 1e6), b=st.floats(0, 1e3),
       e=st.floats(0.5, 2.5))
def test_unilateral_contact_never_pulls(d, dd, k, b, e):
    assert KelvinVoigt(k, b).normal_force(d, dd) >= 0.0
    assert HuntCrossley(k, b, e).normal_force(d, dd) >= 0.0


def test_hunt_crossley_is_3_4_and_reduces_to_kv_spring_for_n_1():
    # thesis (3.4): f = K x^n + B x^n xdot; for n = 1 the spring is linear (docs/theory.md §1.2
    # the spring is nonlinear for n != 1, not n != 0)
    hc = HuntCrossley(1e4, 50.0, 1.5, unilateral=False)
    d, v = 0.003, 0.2
    assert hc.normal_force(d, v) == pytest.approx(1e4 * d**1.5 + 50 * d**1.5 * v)
    hc1 = HuntCrossley(1e4, 0.0, 1.0)
    assert hc1.normal_force(d, 0.0) == pytest.approx(KelvinVoigt(1e4, 0.0).normal_force(d, 0.0))
    assert hc.normal_force(-d, v) == 0.0


@settings(max_examples=60, deadline=None)
@given(n=st.tuples(finite, finite, finite).filter(lambda v: np.linalg.norm(v) > 0.1),
       depth=st.floats(-0.01, 0.01), t=st.tuples(finite, finite, finite))
def test_plane_of_any_orientation_pushes_along_its_outward_normal(n, depth, t):
    n = np.array(n) / np.linalg.norm(n)
    p = np.array([0.1, -0.2, 0.3])
    env = Environment(Plane(p, n), KelvinVoigt(1e4, 0.0))
    tang = np.array(t) - (np.array(t) @ n) * n  # move along the surface: no effect
    x = p - depth * n + tang
    f = env.force_on_robot(x, np.zeros(3))
    # (4.31)-(4.32): f_ext = -k_E n n^T (x - x_E) inside, 0 outside
    expected = -1e4 * np.outer(n, n) @ (x - p) if depth >= 0 else np.zeros(3)
    np.testing.assert_allclose(f, expected, atol=1e-9)
    np.testing.assert_allclose(env.force_on_environment(x, np.zeros(3)), -f)


def test_plane_rejects_a_zero_normal():
    with pytest.raises(InputError, match="normal"):
        Plane(np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match="stiffness"):
        KelvinVoigt(-1.0, 0.0)


@settings(max_examples=100, deadline=None)
@given(v=st.tuples(finite, finite, finite), depth=st.floats(1e-4, 0.01), mu=st.floats(0.01, 1.0))
def test_friction_opposes_sliding_and_is_bounded_by_mu_fn(v, depth, mu):
    n = np.array([0.0, 1.0, 0.0])
    env = Environment(Plane(np.zeros(3), n), KelvinVoigt(1e4, 10.0), CoulombFriction(mu, 1e-3))
    x = -depth * n
    xd = np.array(v)
    f = env.force_on_robot(x, xd)
    fn = float(env.normal_force(x, xd))
    ft = f - (f @ n) * n
    vt = xd - (xd @ n) * n
    assert ft @ vt <= 1e-15  # opposes the sliding velocity
    assert np.linalg.norm(ft) <= mu * fn * (1 + 1e-12)
    # no contact, no friction
    np.testing.assert_array_equal(env.force_on_robot(depth * n, xd), np.zeros(3))


def test_compiled_kernel_matches_numpy_environment():
    rng = np.random.default_rng(3)
    for law in (KelvinVoigt(5e4, 25.0), KelvinVoigt(5e4, 25.0, unilateral=False),
                HuntCrossley(2e4, 40.0, 1.3)):
        n = rng.normal(size=3)
        env = Environment(Plane(rng.normal(size=3) * 0.1, n), law, CoulombFriction(0.3, 1e-3))
        prm = env.kernel_params()
        for _ in range(200):
            x = env.plane.point + rng.normal(size=3) * 0.005
            xd = rng.normal(size=3) * 0.2
            k = contact_force(prm, *x, *xd)
            np.testing.assert_allclose(k[:3], env.force_on_robot(x, xd), rtol=1e-12, atol=1e-12)
            assert k[3] == pytest.approx(float(env.normal_force(x, xd)), abs=1e-12)


def test_mass_dropped_on_a_kelvin_voigt_wall_matches_solve_ivp():
    # Physics cross-check: a 1-DOF mass under gravity falls onto the wall.  Our plane,
    # force law and fixed-step Dormand-Prince against scipy's adaptive RK45 with an
    # independently written unilateral Kelvin-Voigt force and event-located contact.
    m, k, b, g = 0.5, 2e4, 15.0, 9.81
    env = Environment(Plane(np.zeros(3), np.array([0.0, 1.0, 0.0])), KelvinVoigt(k, b))

    def ours(t, s, stage=0):
        x = np.array([0.0, s[0], 0.0])
        xd = np.array([0.0, s[1], 0.0])
        return np.array([s[1], env.force_on_robot(x, xd)[1] / m - g])

    def independent(t, s):
        y, v = s
        f = max(0.0, -k * y - b * v) if y < 0.0 else 0.0
        return [v, f / m - g]

    y0 = np.array([0.02, 0.0])
    T, h = 2.0, 1e-4
    ts = np.arange(0.0, T + h / 2, h)
    s = y0.copy()
    traj = [s]
    for t in ts[:-1]:
        s = dormand_prince_step(ours, t, s, h)
        traj.append(s)
    traj = np.array(traj)
    first = ts <= 0.1
    ref = solve_ivp(independent, (0.0, 0.1), y0, method="RK45", rtol=1e-10, atol=1e-13,
                    t_eval=ts[first], max_step=2e-5)
    # through the first impact and rebound (the force jumps by b v at touch-down, so a
    # fixed step is only first-order accurate there; later bounces amplify timing shifts)
    assert traj[first, 0].min() < -1e-4  # it did hit the wall
    np.testing.assert_allclose(traj[first, 0], ref.y[0], atol=5e-7)
    np.testing.assert_allclose(traj[first, 1], ref.y[1], atol=5e-5)
    # rebound speed: coefficient of restitution of the damped contact, both ways
    up = ts[first] > 0.09
    assert np.max(traj[first, 1][up]) == pytest.approx(np.max(ref.y[1][up]), rel=1e-3)
    # and the physics: it comes to rest at the static penetration m g / k
    assert traj[-1, 0] == pytest.approx(-m * g / k, rel=0.05)
