"""n-joint flexible-joint closed loop (Panda): control law, passivity, press equilibrium.

Expected values come from physics: finite-difference gradients of the task
potential, scipy's rotation quaternions, the storage function's conservation
order, and the static equilibrium of the flexible-joint system with the
Cartesian law solved by scipy's root finder.
"""

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from scipy.optimize import root  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from impedance_pbd.contact import (  # noqa: E402
    CoulombFriction,
    Environment,
    HuntCrossley,
    KelvinVoigt,
    Plane,
)
from impedance_pbd.control import (  # noqa: E402
    CartesianGainsN,
    cartesian_input_n,
    quaternion_error,
    static_link_position_n,
    task_potential_n,
)
from impedance_pbd.robots import panda  # noqa: E402
from impedance_pbd.simulation import (  # noqa: E402
    NLinkReferences,
    NLinkSetup,
    rest_state_nlink,
    simulate_nlink,
    storage_function_nlink,
)


@pytest.fixture(scope="module")
def arm():
    return panda()


def rot(axis, deg):
    return Rotation.from_rotvec(np.radians(deg) * np.asarray(axis, float)).as_matrix()


def test_quaternion_error_against_scipy():
    rng = np.random.default_rng(0)
    for _ in range(20):
        R_ref = Rotation.random(random_state=rng).as_matrix()
        R = Rotation.random(random_state=rng).as_matrix()
        eta, eps = quaternion_error(R, R_ref)
        qx, qy, qz, qw = Rotation.from_matrix(R_ref.T @ R).as_quat()
        s = 1.0 if qw >= 0 else -1.0
        np.testing.assert_allclose([eta, *eps], s * np.array([qw, qx, qy, qz]), atol=1e-12)


def test_q_bar_solves_the_static_joint_equation(arm):
    th = arm.home + 0.1
    qb = static_link_position_n(arm, th)
    np.testing.assert_allclose(qb + arm.gravity(qb) / arm.joint_stiffness, th, atol=1e-14)


def test_stiffness_torque_is_the_gradient_of_the_task_potential(arm):
    gains = CartesianGainsN(stiffness=[[1500, 200, 0], [200, 800, 0], [0, 0, 2500]],
                            damping=0.0, rotational_stiffness=np.diag([40.0, 60.0, 20.0]))
    x0, R0 = arm.end_effector_pose(arm.home)
    x_ref = x0 + [0.03, -0.02, 0.05]
    R_ref = R0 @ rot([1, 2, 0.5], 25.0)
    th = arm.home + 0.05
    u, info = cartesian_input_n(arm, gains, th, np.zeros(7), x_ref, R_ref=R_ref)
    grad = np.zeros(7)
    h = 1e-6
    for i in range(7):
        e = np.zeros(7)
        e[i] = h
        grad[i] = (task_potential_n(arm, gains, th + e, x_ref, R_ref)
                   - task_potential_n(arm, gains, th - e, x_ref, R_ref)) / (2 * h)
    np.testing.assert_allclose(u - arm.gravity(info["q_bar"]), -grad, atol=1e-6)
    assert np.abs(grad).max() > 1.0


def test_nullspace_torque_makes_no_task_force(arm):
    base = dict(stiffness=2000.0, damping=50.0, rotational_stiffness=30.0,
                rotational_damping=3.0)
    g0 = CartesianGainsN(**base)
    g1 = CartesianGainsN(**base, nullspace_stiffness=5.0, nullspace_damping=2.0)
    x0, R0 = arm.end_effector_pose(arm.home)
    th, thd = arm.home + 0.02, np.linspace(-0.3, 0.3, 7)
    u0, info = cartesian_input_n(arm, g0, th, thd, x0, R_ref=R0)
    u1, _ = cartesian_input_n(arm, g1, th, thd, x0, R_ref=R0, theta_null=arm.home - 0.2)
    tn = u1 - u0
    Jb = info["J_bar"]
    assert np.linalg.norm(tn) > 0.1
    np.testing.assert_allclose(np.linalg.solve(Jb @ Jb.T, Jb @ tn), 0.0, atol=1e-10)


@pytest.mark.parametrize("law", [KelvinVoigt(8e3, 40.0), KelvinVoigt(8e3, 40.0, unilateral=False),
                                 HuntCrossley(3e5, 2e3, 1.5)])
def test_inlined_contact_equals_environment(arm, law):
    from impedance_pbd.simulation._nlink import _Loop

    env = Environment(Plane(point=[0.3, 0.0, 0.4], normal=[0.1, 0.2, 1.0]), law,
                      CoulombFriction(0.3, 1e-3))
    x0, R0 = arm.end_effector_pose(arm.home)
    loop = _Loop(NLinkSetup(arm, CartesianGainsN(), env), NLinkReferences(x=x0[None]))
    rng = np.random.default_rng(7)
    for _ in range(50):
        x = env.plane.point + rng.normal(0.0, 0.01, 3)
        xd = rng.normal(0.0, 0.3, 3)
        f, fn = loop.contact_force(x, xd)
        np.testing.assert_allclose(f, env.force_on_robot(x, xd), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(fn, env.normal_force(x, xd), rtol=1e-13, atol=1e-12)


def test_rest_is_an_equilibrium(arm):
    x0, R0 = arm.end_effector_pose(arm.home)
    gains = CartesianGainsN(stiffness=2000.0, damping=80.0, rotational_stiffness=50.0,
                            rotational_damping=5.0, nullspace_damping=0.5)
    r = simulate_nlink(NLinkSetup(arm, gains), NLinkReferences(x=np.tile(x0, (200, 1)),
                                                                 rotation=R0))
    np.testing.assert_allclose(r.x, np.tile(x0, (200, 1)), atol=1e-12)
    np.testing.assert_allclose(r.q, np.tile(arm.home, (200, 1)), atol=1e-12)


def _energy_run(arm, dt, damped, T=0.12, contact=True):
    j = arm.joints
    arm2 = panda()
    # no torque saturation: a clipped torque is not the law whose storage this is
    arm2.attach_joints(j.replace(damping=j.damping if damped else 0.0, torque_limit=np.inf))
    gains = CartesianGainsN(stiffness=np.diag([1500.0, 1000.0, 2000.0]),
                            damping=60.0 if damped else 0.0,
                            rotational_stiffness=30.0,
                            rotational_damping=2.0 if damped else 0.0,
                            nullspace_damping=0.5 if damped else 0.0,
                            inertia_scaling=0.5 * j.rotor_inertia)
    x0, R0 = arm2.end_effector_pose(arm2.home)
    n = int(round(T / dt)) + 1
    refs = NLinkReferences(x=np.tile(x0 + [0.02, -0.02, -0.03], (n, 1)),
                           rotation=R0 @ rot([0, 1, 0], 4.0))
    env = Environment(Plane(point=x0 - [0, 0, 0.015], normal=[0, 0, 1]),
                      KelvinVoigt(5e3, 20.0 if damped else 0.0, unilateral=False))
    setup = NLinkSetup(arm2, gains, env if contact else None, timing="continuous", dt=dt)
    r = simulate_nlink(setup, refs)
    return storage_function_nlink(setup, refs, r)["total"], r


def test_storage_conserved_to_fifth_order_without_damping(arm):
    # free space: the contact's kink at zero penetration lowers the integrator's order
    drift = []
    for dt in (1e-3, 5e-4):
        V, r = _energy_run(arm, dt, damped=False, contact=False)
        assert np.ptp(r.x[:, 2]) > 0.01  # it moved
        drift.append(abs(V[-1] - V[0]))
    assert drift[0] < 1e-4 * V[0]
    assert drift[0] / drift[1] > 16.0  # 5th order: 32 per halving


def test_storage_never_increases_with_damping(arm):
    V, r = _energy_run(arm, 1e-3, damped=True, T=0.3)
    assert r.f_n.max() > 1.0
    assert np.max(np.diff(V)) < 1e-9
    assert V[0] - V[-1] > 0.1


def test_press_matches_exact_equilibrium(arm):
    x0, R0 = arm.end_effector_pose(arm.home)
    kx, kE = 2000.0, 1e4
    gains = CartesianGainsN(stiffness=kx, damping=80.0, rotational_stiffness=50.0,
                            rotational_damping=5.0, nullspace_stiffness=2.0,
                            nullspace_damping=1.0)
    plane = Plane(point=x0 - [0, 0, 0.01], normal=[0, 0, 1])
    env = Environment(plane, KelvinVoigt(kE, 50.0))
    x_ref = plane.point + [0.0, 0.0, -10.0 / kx]
    theta_null = rest_state_nlink(arm, arm.home)[14:21]
    n = 1500
    refs = NLinkReferences(x=np.tile(x_ref, (n, 1)), rotation=R0, theta_null=theta_null)
    r = simulate_nlink(NLinkSetup(arm, gains, env), refs)
    K = arm.joint_stiffness

    def residual(z):
        q, th = z[:7], z[7:]
        x = arm.forward_kinematics(q)
        f = env.force_on_robot(x, np.zeros(3))
        u, _ = cartesian_input_n(arm, gains, th, np.zeros(7), x_ref, R_ref=R0,
                                 theta_null=theta_null)
        return np.concatenate([K * (th - q) + arm.jacobian(q).T @ f - arm.gravity(q),
                               u - K * (th - q)])

    y0 = rest_state_nlink(arm, arm.home)
    sol = root(residual, np.concatenate([y0[:7], y0[14:21]]))
    assert sol.success and np.abs(sol.fun).max() < 1e-9
    x_eq = arm.forward_kinematics(sol.x[:7])
    f_eq = env.normal_force(x_eq, np.zeros(3))
    # springs in series along z over the 5 mm from surface to setpoint: controller 1/k_x,
    # surface 1/k_E and the joints' compliance (J K^-1 J^T)_zz (about 3 % softer)
    Jz = arm.jacobian(arm.home)[2]
    f_series = 0.005 / (1.0 / kx + 1.0 / kE + Jz @ (Jz / K))
    assert abs(f_eq - f_series) < 0.03 * f_series
    assert abs(r.f_n[-1] - f_eq) < 1e-3 * f_eq
    np.testing.assert_allclose(r.x[-1], x_eq, atol=1e-5)
