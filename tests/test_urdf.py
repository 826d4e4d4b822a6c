"""Arms from URDF (UrdfArm) against physics and against Pinocchio's own algorithms.

Expected values come from closed forms (a pendulum), from finite differences of
other quantities (Jacobian from FK, g from V, Mdot from M) and from Pinocchio
algorithms the arm does not use for that quantity (RNEA columns for M, the full
model for the reduced one), never from the arm's own output for the same thing.
"""

import math

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from impedance_pbd.errors import InputError  # noqa: E402
from impedance_pbd.robots import FlexibleJoints, UrdfArm, load_arm_config, panda  # noqa: E402
from impedance_pbd.robots._panda import example_robot_data_file  # noqa: E402

M_LINK, L_COM, I_YY, G0 = 1.3, 0.4, 0.02, 9.81

PENDULUM = f"""<?xml version="1.0"?>
<robot name="pendulum">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="{L_COM} 0 0"/><mass value="{M_LINK}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="{I_YY}" iyz="0" izz="0.03"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2.5" effort="40" velocity="3"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="arm"/><child link="tip"/>
    <origin xyz="{2 * L_COM} 0 0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def arm():
    return panda()


def random_q(arm, rng):
    lo, hi = arm.limits.lower, arm.limits.upper
    return lo + (hi - lo) * rng.uniform(0.05, 0.95, arm.dof)


def test_pendulum_against_closed_form():
    p = UrdfArm(PENDULUM, "tip")
    assert p.dof == 1
    for q in (-1.1, 0.0, 0.7, 2.2):
        qv = np.array([q])
        # rotation about +y by q: x = R_y(q) (2l, 0, 0) = (2l cos q, 0, -2l sin q)
        np.testing.assert_allclose(p.forward_kinematics(qv),
                                   [2 * L_COM * math.cos(q), 0.0, -2 * L_COM * math.sin(q)],
                                   atol=1e-14)
        np.testing.assert_allclose(p.mass_matrix(qv), [[I_YY + M_LINK * L_COM**2]], rtol=1e-13)
        # V = m g z_c = -m g l sin q, g = dV/dq = -m g l cos q
        np.testing.assert_allclose(p.potential_energy(qv), -M_LINK * G0 * L_COM * math.sin(q),
                                   atol=1e-13)
        np.testing.assert_allclose(p.gravity(qv), [-M_LINK * G0 * L_COM * math.cos(q)],
                                   atol=1e-13)
        J = p.geometric_jacobian(qv)
        np.testing.assert_allclose(J[:, 0], [-2 * L_COM * math.sin(q), 0.0,
                                             -2 * L_COM * math.cos(q), 0.0, 1.0, 0.0],
                                   atol=1e-14)
    np.testing.assert_allclose(p.limits.lower, [-2.0])
    np.testing.assert_allclose(p.limits.upper, [2.5])
    np.testing.assert_allclose(p.limits.effort, [40.0])
    np.testing.assert_allclose(p.limits.velocity, [3.0])


def test_panda_model_and_limits(arm):
    assert arm.dof == 7
    assert arm.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_allclose(arm.limits.effort, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_allclose(arm.limits.lower[3], -3.0718)
    np.testing.assert_allclose(arm.limits.upper[3], -0.0698)
    np.testing.assert_allclose(arm.limits.upper[5], 3.7525)
    assert arm.limits.violations(arm.home) == []
    assert arm.limits.violations(np.zeros(7)) == [3]  # joint 4 must be negative
    # Franka's ready pose: the end-effector (hand TCP) at (0.307, 0, 0.487) m, the
    # O_T_EE libfranka reports there (published to 1 mm), tool axis straight down
    x, R = arm.end_effector_pose(arm.home)
    np.testing.assert_allclose(x, [0.307, 0.0, 0.487], atol=1e-3)
    np.testing.assert_allclose(R[:, 2], [0.0, 0.0, -1.0], atol=1e-12)  # tool points down


def test_reduced_model_equals_full_model_with_fingers_at_zero(arm):
    full = pin.buildModelFromUrdf(example_robot_data_file("panda_description/urdf/panda.urdf"))
    data = full.createData()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = random_q(arm, rng)
        qf = np.concatenate([q, [0.0, 0.0]])
        Mf = pin.crba(full, data, qf)
        Mf = np.triu(Mf) + np.triu(Mf, 1).T
        np.testing.assert_allclose(arm.mass_matrix(q), Mf[:7, :7], atol=1e-12)
        np.testing.assert_allclose(arm.gravity(q), pin.computeGeneralizedGravity(
            full, data, qf)[:7], atol=1e-11)
        pin.framesForwardKinematics(full, data, qf)
        np.testing.assert_allclose(arm.forward_kinematics(q),
                                   data.oMf[full.getFrameId("panda_hand_tcp")].translation,
                                   atol=1e-14)


def test_mass_matrix_spd_and_equal_to_rnea_columns(arm):
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = random_q(arm, rng)
        M = arm.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=0)
        assert np.linalg.eigvalsh(M).min() > 1e-4
        z = np.zeros(7)
        g = pin.rnea(arm.model, arm.model.createData(), q, z, z)
        cols = np.column_stack([pin.rnea(arm.model, arm.model.createData(), q, z, e) - g
                                for e in np.eye(7)])
        np.testing.assert_allclose(M, cols, atol=1e-10)


def test_coriolis_skew_and_velocity_product(arm):
    rng = np.random.default_rng(3)
    eps = 1e-6
    for _ in range(8):
        q = random_q(arm, rng)
        qd = rng.normal(0.0, 1.0, 7)
        C = arm.coriolis_matrix(q, qd)
        Mdot = (arm.mass_matrix(q + eps * qd) - arm.mass_matrix(q - eps * qd)) / (2 * eps)
        S = Mdot - 2.0 * C
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-7)
        h_rnea = pin.rnea(arm.model, arm.model.createData(), q, qd, np.zeros(7)) - arm.gravity(q)
        np.testing.assert_allclose(C @ qd, h_rnea, atol=1e-10)
        np.testing.assert_allclose(arm.velocity_product(q, qd), h_rnea, atol=1e-10)


def test_gravity_is_gradient_of_potential_and_its_jacobian(arm):
    rng = np.random.default_rng(4)
    eps = 1e-6
    for _ in range(8):
        q = random_q(arm, rng)
        E = np.eye(7) * eps
        dV = np.array([(arm.potential_energy(q + e) - arm.potential_energy(q - e)) / (2 * eps)
                       for e in E])
        np.testing.assert_allclose(arm.gravity(q), dV, atol=1e-7)
        dg = np.column_stack([(arm.gravity(q + e) - arm.gravity(q - e)) / (2 * eps) for e in E])
        np.testing.assert_allclose(arm.gravity_jacobian(q), dg, atol=1e-7)
        G = arm.gravity_jacobian(q)
        np.testing.assert_allclose(G, G.T, atol=1e-10)  # Hessian of V


def test_jacobian_against_finite_differences_of_pose(arm):
    rng = np.random.default_rng(5)
    eps = 1e-6
    for _ in range(8):
        q = random_q(arm, rng)
        J = arm.geometric_jacobian(q)
        assert J.shape == (6, 7)
        _, R0 = arm.end_effector_pose(q)
        for i in range(7):
            e = np.zeros(7)
            e[i] = eps
            xp, Rp = arm.end_effector_pose(q + e)
            xm, Rm = arm.end_effector_pose(q - e)
            np.testing.assert_allclose(J[:3, i], (xp - xm) / (2 * eps), atol=1e-8)
            # angular velocity in base axes: R0 log(Rm^T Rp) / (2 eps)
            w = R0 @ pin.log3(Rm.T @ Rp) / (2 * eps)
            np.testing.assert_allclose(J[3:, i], w, atol=1e-8)
        np.testing.assert_allclose(arm.jacobian(q), J[:3], atol=0)


def test_forward_dynamics_solves_the_link_equation(arm):
    rng = np.random.default_rng(6)
    for _ in range(5):
        q = random_q(arm, rng)
        qd = rng.normal(0.0, 1.0, 7)
        tau = rng.normal(0.0, 10.0, 7)
        qdd = arm.forward_dynamics(q, qd, tau)
        lhs = arm.mass_matrix(q) @ qdd + arm.coriolis_matrix(q, qd) @ qd + arm.gravity(q)
        np.testing.assert_allclose(lhs, tau, atol=1e-9)


def test_inverse_kinematics_reaches_pose(arm):
    x0, R0 = arm.end_effector_pose(arm.home)
    target = x0 + np.array([0.05, -0.08, -0.1])
    q = arm.inverse_kinematics(target, arm.home, rotation=R0)
    x, R = arm.end_effector_pose(q)
    np.testing.assert_allclose(x, target, atol=1e-9)
    np.testing.assert_allclose(R, R0, atol=1e-9)
    with pytest.raises(InputError, match="not reached"):
        arm.inverse_kinematics([3.0, 0.0, 0.5], arm.home)


def test_bad_models_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="no frame 'nope'"):
        UrdfArm(PENDULUM, "nope")
    path = example_robot_data_file("panda_description/urdf/panda.urdf")
    with pytest.raises(InputError, match="serial chain"):
        UrdfArm(path, "panda_hand_tcp")  # fingers not locked: a branch off the chain
    with pytest.raises(InputError, match="no joint 'x'"):
        UrdfArm(path, "panda_hand_tcp", locked_joints=["x"])
    with pytest.raises(InputError, match="no such file"):
        UrdfArm(tmp_path / "missing.urdf", "tip")


def test_flexible_joints_and_config(tmp_path):
    fj = FlexibleJoints(stiffness=[100.0, 200.0], rotor_inertia=0.5)
    np.testing.assert_allclose(fj.rotor_inertia, [0.5, 0.5])
    np.testing.assert_allclose(fj.torque_limit, [np.inf, np.inf])
    with pytest.raises(InputError, match="rotor_inertia"):
        FlexibleJoints(stiffness=[100.0, 200.0], rotor_inertia=[1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="stiffness"):
        FlexibleJoints(stiffness=[100.0, -1.0], rotor_inertia=1.0)
    urdf = tmp_path / "p.urdf"
    urdf.write_text(PENDULUM)
    cfg = tmp_path / "arm.toml"
    cfg.write_text('[robot]\nname = "pend"\nurdf = "p.urdf"\nee_frame = "tip"\n'
                   '[joints]\nstiffness = 500.0\nrotor_inertia = 0.01\ndamping = 0.2\n')
    a = load_arm_config(cfg).build()
    np.testing.assert_allclose(a.joint_stiffness, [500.0])
    np.testing.assert_allclose(a.joints.damping, [0.2])
    cfg.write_text('[robot]\nurdf = "p.urdf"\nee_frame = "tip"\n'
                   '[joints]\nstiffness = 500.0\nrotor_inertia = 0.01\nstiffnes = 1\n')
    with pytest.raises(InputError, match=r"\[joints\] unknown key\(s\) \['stiffnes'\]"):
        load_arm_config(cfg)
    cfg.write_text('[robot]\nurdf = "p.urdf"\nee_frame = "tip"\n'
                   '[joints]\nstiffness = [1.0, 2.0]\nrotor_inertia = 0.01\n')
    with pytest.raises(InputError, match="2 entries, the URDF 1 joints"):
        load_arm_config(cfg).build()


def test_shipped_panda_joint_data(arm):
    # robots/arms/panda.toml takes K and D from the URDF's <dynamics K=.. D=..> attributes
    import xml.etree.ElementTree as ET

    root = ET.parse(arm.source).getroot()
    dyn = {j.get("name"): j.find("dynamics") for j in root.iter("joint")}
    K = [float(dyn[n].get("K")) for n in arm.joint_names]
    D = [float(dyn[n].get("D")) for n in arm.joint_names]
    np.testing.assert_allclose(arm.joint_stiffness, K)
    np.testing.assert_allclose(arm.joints.damping, D)
    np.testing.assert_allclose(arm.rotor_inertia, 0.1)
    np.testing.assert_allclose(arm.joints.torque_limit, arm.limits.effort)
