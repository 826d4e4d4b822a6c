"""Controllers (docs/theory.md §4): gravity compensation, joint/Cartesian laws, (4.30),
transitions."""

import numpy as np
import pytest
from scipy.signal import lsim

from impedance_pbd import InputError
from impedance_pbd.control import (
    ControllerConfig,
    ControlReference,
    ImpedanceGains,
    Transition,
    blend_gains,
    control_input,
    controller_torque,
    hysteresis_step,
    link_side_pose,
    motor_gravity,
    motor_reference,
    motor_torque,
    normal_tangential_stiffness,
    static_link_position,
)
from impedance_pbd.control._kernels import controller_torque as controller_kernel
from impedance_pbd.robots import LaboratoryArm, SimulationArm

ROBOTS = [SimulationArm(), LaboratoryArm()]


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_fixed_point_iteration_inverts_h(robot):
    # (5.10)-(5.11): q_hat_{n+1} = theta - K^-1 g(q_hat_n); n = 5 inverts h(q) = q + K^-1 g(q)
    rng = np.random.default_rng(0)
    K = robot.joint_stiffness
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, 2)
        theta = q + robot.gravity(q) / K  # (4.14)
        np.testing.assert_allclose(static_link_position(robot, theta, 5), q, atol=1e-14)
        # one iteration is not enough: the error contracts by ||K^-1 dg/dq|| per step
        ratio = np.linalg.norm(robot.gravity_jacobian(q) / K[:, None], 2)
        assert ratio < 0.01  # docs/theory.md §4.2: about 0.003 on the simulation arm
        e1 = np.abs(static_link_position(robot, theta, 1) - q).max()
        e2 = np.abs(static_link_position(robot, theta, 2) - q).max()
        assert e2 <= 1.5 * ratio * e1 + 1e-16  # ratio taken at q, not along the path
        assert motor_gravity(robot, theta) == pytest.approx(robot.gravity(q), abs=1e-10)


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_newton_option_reaches_the_same_static_link_position(robot):
    # gravity_solver="newton": 2 Newton steps land on the fixed point of (5.10)-(5.11)
    rng = np.random.default_rng(5)
    for _ in range(20):
        theta = rng.uniform(-1.5, 1.5, 2)
        fp = static_link_position(robot, theta, 5)
        nt = static_link_position(robot, theta, 2, "newton")
        np.testing.assert_allclose(nt, fp, atol=2e-15)
    K, B = robot.joint_stiffness, robot.rotor_inertia
    g = ImpedanceGains(stiffness_x=1e4, damping_x=100.0, inertia_scaling=B)
    for solver, n in (("fixed-point", 5), ("newton", 2)):
        cfg = ControllerConfig(law="cartesian", free=g, gravity_solver=solver,
                               gravity_iterations=n)
        r = np.zeros(18)
        got = controller_kernel(robot.arm_id, robot.kernel_params(), K[0], K[1], B[0], B[1],
                                cfg.kernel_params(1e-3), g.flat(), r, 0.3, -0.4, 0.1, 0.2,
                                1.0, 2.0)
        want = controller_torque(robot, cfg, g, np.array([0.3, -0.4]), np.array([0.1, 0.2]),
                                 np.array([1.0, 2.0]), ControlReference())
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def test_motor_reference_is_h_and_its_derivatives():
    robot = SimulationArm()
    t = np.linspace(0, 1, 2001)
    q = np.column_stack([0.3 + 0.5 * np.sin(2 * t), -0.4 + 0.3 * np.cos(3 * t)])
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    th, thd, thdd = motor_reference(robot, q, qd, qdd)
    np.testing.assert_allclose(th, q + np.array([robot.gravity(x) for x in q]) / 5000.0)
    # derivatives of theta(t) = h(q(t)) by finite differences
    s = slice(10, -10)
    np.testing.assert_allclose(thd[s], np.gradient(th, t, axis=0)[s], atol=2e-6)
    np.testing.assert_allclose(thdd[s], np.gradient(thd, t, axis=0)[s], atol=2e-4)


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_link_jacobian_is_the_exact_gradient_of_lambda_q_bar(robot):
    # docs/theory.md §4.3: J_bar = J(q_bar) (I + K^-1 dg/dq)^-1 = d Lambda(q_bar(theta)) / d theta
    theta = np.array([0.7, -0.5])
    x, J = link_side_pose(robot, theta, "link", 8)
    eps = 1e-6
    num = np.column_stack([
        (link_side_pose(robot, theta + eps * e, "link", 8)[0]
         - link_side_pose(robot, theta - eps * e, "link", 8)[0]) / (2 * eps)
        for e in np.eye(2)])
    np.testing.assert_allclose(J, num, atol=1e-8)
    # the plain variant J(q_bar) is only an approximation of it
    _, Jp = link_side_pose(robot, theta, "link-plain", 8)
    assert np.abs(Jp - num).max() > 1e-6
    xm, Jm = link_side_pose(robot, theta, "motor")
    np.testing.assert_allclose(xm, robot.forward_kinematics(theta))
    np.testing.assert_allclose(Jm, robot.jacobian(theta))


def test_joint_law_is_4_9_and_4_10():
    robot = SimulationArm()
    g = ImpedanceGains(stiffness_theta=[[900, 10], [10, 800]], damping_theta=[60, 50],
                       inertia_scaling=[0.08, 0.1])
    cfg = ControllerConfig(law="joint", free=g)
    th, thd, tau = np.array([0.5, -0.4]), np.array([0.2, -0.1]), np.array([3.0, -2.0])
    ref = ControlReference(theta=np.array([0.6, -0.3]), thetad=np.array([0.1, 0.0]),
                           thetadd=np.array([1.0, -2.0]))
    u = (-g.stiffness_theta @ (th - ref.theta) - g.damping_theta @ (thd - ref.thetad)
         + g.inertia_scaling * ref.thetadd + motor_gravity(robot, th))  # (4.10)
    np.testing.assert_allclose(control_input(robot, cfg, g, th, thd, ref), u)
    B = robot.rotor_inertia
    tau_m = B / g.inertia_scaling * u + (1 - B / g.inertia_scaling) * tau  # (4.9)
    np.testing.assert_allclose(controller_torque(robot, cfg, g, th, thd, tau, ref), tau_m)
    # B_theta = B: no torque feedback, tau_m = u
    np.testing.assert_allclose(motor_torque(B, B, u, tau), u)


def test_cartesian_law_is_4_24_and_approximation_is_4_30():
    robot = SimulationArm()
    Kx = np.diag([3e4, 100.0, 0.0])
    Dx = np.diag([1e3, 25.0, 0.0])
    g = ImpedanceGains(stiffness_x=Kx, damping_x=Dx, damping_theta=[500, 400],
                       inertia_scaling=0.1)
    th, thd = np.array([0.8, -0.4]), np.array([0.3, 0.2])
    ref = ControlReference(x=np.array([0.4, 0.45, 0.3]), xd=np.array([0.1, -0.1, 0.0]),
                           theta=np.array([0.75, -0.45]), thetad=np.array([0.1, 0.2]),
                           thetadd=np.array([0.5, 0.5]))
    ff = 0.1 * ref.thetadd + motor_gravity(robot, th)
    for mode in ("motor", "link", "link-plain"):
        cfg = ControllerConfig(law="cartesian", error_at=mode, axes=("x", "y"), free=g)
        x, J = link_side_pose(robot, th, mode)
        u = -J.T @ (Kx @ (x - ref.x) + Dx @ (J @ thd - ref.xd)) + ff  # (4.24)
        np.testing.assert_allclose(control_input(robot, cfg, g, th, thd, ref), u)
        cfg = ControllerConfig(law="joint-approximation", error_at=mode, free=g)
        u = (-J.T @ Kx @ J @ (th - ref.theta) - g.damping_theta @ (thd - ref.thetad)
             + ff)  # (4.30)
        np.testing.assert_allclose(control_input(robot, cfg, g, th, thd, ref), u)
    cfg = ControllerConfig(law="gravity", free=g)  # zero-gravity mode
    np.testing.assert_allclose(control_input(robot, cfg, g, th, thd, ref),
                               motor_gravity(robot, th))


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_compiled_controller_matches_numpy(robot):
    rng = np.random.default_rng(7)
    K, B = robot.joint_stiffness, robot.rotor_inertia
    for law in ("joint", "cartesian", "joint-approximation", "gravity"):
        for grav in ("motor", "plain", "none"):
            for mode in ("motor", "link", "link-plain"):
                A = rng.normal(size=(3, 3))
                g = ImpedanceGains(stiffness_x=A @ A.T * 1e4, damping_x=np.diag([300, 20, 5]),
                                   stiffness_theta=[[900, 5], [5, 700]],
                                   damping_theta=[[60, 1], [1, 40]],
                                   inertia_scaling=B * rng.uniform(0.3, 1.0, 2))
                cfg = ControllerConfig(law=law, gravity=grav, error_at=mode, free=g)
                gm, _ = cfg.gain_sets()
                th, thd, tau = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2) * 5
                r = np.zeros(18)
                r[:12] = rng.normal(size=12) * 0.3
                ref = ControlReference(r[0:3], r[3:6], r[6:8], r[8:10], r[10:12])
                want = controller_torque(robot, cfg, gm, th, thd, tau, ref)
                got = controller_kernel(robot.arm_id, robot.kernel_params(), K[0], K[1], B[0],
                                        B[1], cfg.kernel_params(1e-3), gm.flat(), r, th[0],
                                        th[1], thd[0], thd[1], tau[0], tau[1])
                np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-9)


def test_gains_validation_and_directional_stiffness():
    with pytest.raises(InputError, match="positive semidefinite"):
        ImpedanceGains(stiffness_x=[-1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="symmetric"):
        ImpedanceGains(stiffness_x=[[1, 2, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(InputError, match="inertia_scaling"):
        ImpedanceGains(inertia_scaling=0.0)
    with pytest.raises(InputError, match="axes"):
        ControllerConfig(axes=("x", "w"))
    # K_x = k_f n n^T + k_p (I - n n^T) for any normal (case B before (4.46))
    rng = np.random.default_rng(1)
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    K = normal_tangential_stiffness(n, 100.0, 3e4)
    np.testing.assert_allclose(K @ n, 100.0 * n)
    t = np.cross(n, rng.normal(size=3))
    np.testing.assert_allclose(K @ t, 3e4 * t, rtol=1e-12)
    ImpedanceGains(stiffness_x=K)  # symmetric PSD: accepted


def test_hysteresis_follows_fig_4_4():
    tr = Transition(force_high=2.5, force_low=0.0)
    assert hysteresis_step(0, 2.5, tr) == 0  # must exceed the upper threshold
    assert hysteresis_step(0, 2.6, tr) == 1
    assert hysteresis_step(1, 1.0, tr) == 1  # safety region: keeps its value
    assert hysteresis_step(0, 1.0, tr) == 0
    # docs/theory.md §4.6: with f_low = 0 a strict test never fires; non-strict does
    assert hysteresis_step(1, 0.0, tr) == 0
    with pytest.raises(InputError, match="force_low"):
        Transition(force_high=1.0, force_low=2.0)


def test_filtering_q_once_equals_filtering_every_gain():
    # (5.1) is linear with unit DC gain: filter(G_free + (G_con - G_free) Q)
    # = G_free + (G_con - G_free) filter(Q)  (documented in control/_transition.py)
    wn, z = 30.0, 1.0
    sys = ([wn * wn], [1.0, 2 * z * wn, wn * wn])
    t = np.linspace(0, 1, 2001)
    Q = ((t > 0.2) & (t < 0.6)).astype(float)
    free = ImpedanceGains(stiffness_x=np.diag([6000, 6000, 0.0]), damping_x=400.0,
                          inertia_scaling=0.1592)
    con = ImpedanceGains(stiffness_x=np.diag([6000, 200, 0.0]),
                         damping_x=np.diag([400, 200, 400.0]), inertia_scaling=0.1)
    _, s, _ = lsim(sys, Q, t)
    G = free.flat()[None, :] + (con.flat() - free.flat())[None, :] * Q[:, None]
    # every gain filtered on its own, starting at rest at its initial value
    each = np.column_stack([lsim(sys, G[:, j] - G[0, j], t)[1] + G[0, j]
                            for j in range(G.shape[1])])
    blended = np.array([blend_gains(free, con, si).flat() for si in s[::100]])
    np.testing.assert_allclose(each[::100], blended, rtol=1e-9, atol=1e-9)
