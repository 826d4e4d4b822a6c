"""The arms' dynamics against an independent rigid-body library (Pinocchio).

The Pinocchio models are built from the DH tables (B.1, C.1) and the body
data (table B.2, (C.11)), not from the closed forms, so agreement checks
(B.14), (B.16), (B.17), (B.19) and the laboratory arm's point-mass model.
DH ``A_i = Rot_z(theta_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i)``: joint i
rotates about z_{i-1}, so each revolute joint sits at the previous DH frame
and the constant part ``Trans_z(d) Trans_x(a) Rot_x(alpha)`` of its row is the
placement of the next joint (or of the link body) in the joint frame.

Finding: the printed (B.16)/(B.17) agree with Pinocchio to round-off,
including the products-of-inertia terms when ``I2xy`` etc. are read as the
entries of the inertia tensor (docs/theory.md §3.2's sympy check confirmed); the
library therefore implements them as printed.
"""

import math

import numpy as np
import pytest

from impedance_pbd.robots import LaboratoryArm, SimulationArm

pin = pytest.importorskip("pinocchio")

TOL = 1e-10


def se3_dh_const(d, a, alpha):
    """Trans_z(d) Trans_x(a) Rot_x(alpha) as a Pinocchio SE3."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    R = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    return pin.SE3(R, np.array([a, 0.0, d]))


def se3_dh(theta, d, a, alpha):
    """A full (fixed) DH row Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)."""
    ct, st = math.cos(theta), math.sin(theta)
    Rz = pin.SE3(np.array([[ct, -st, 0.0], [st, ct, 0.0], [0.0, 0.0, 1.0]]), np.zeros(3))
    return Rz * se3_dh_const(d, a, alpha)


def build_simulation_arm(arm):
    """Two RZ joints after table B.1, link bodies after table B.2."""
    model = pin.Model()
    F1 = se3_dh_const(0.0, 0.0, -math.pi / 2)  # row 1: alpha = -pi/2, a = 0, d = 0
    F2 = se3_dh_const(arm.l, arm.L, 0.0)  # row 2: alpha = 0, a = L, d = l
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    # link 1: c.o.g. at l1cz on z1, tensor I1 about the c.o.g. in frame 1
    body1 = pin.Inertia(arm.m1, np.array([0.0, 0.0, arm.l1cz]), arm.inertia_tensor_1)
    model.appendBodyToJoint(j1, F1.act(body1), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), F1, "joint2")
    # link 2: c.o.g. at o2 - l2cx x2 - l2cy y2, tensor I2 in frame 2
    body2 = pin.Inertia(arm.m2, np.array([-arm.l2cx, -arm.l2cy, 0.0]), arm.inertia_tensor_2)
    model.appendBodyToJoint(j2, F2.act(body2), pin.SE3.Identity())
    model.gravity = pin.Motion(np.array(arm.gravity_vector), np.zeros(3))
    return model, j2, F2


def build_laboratory_arm(arm):
    """Table C.1 with the four point masses of tables C.2-C.5 / (C.11)."""
    model = pin.Model()
    A1 = se3_dh(0.0, 0.0, 0.0, -math.pi / 2)  # fixed row 1
    F2 = se3_dh_const(0.0, 0.0, -math.pi / 2)  # row 2 (q1)
    F3 = se3_dh_const(arm.l, arm.L1, 0.0)  # row 3 (q2)
    tip = F3 * se3_dh(math.pi / 2 - arm.beta, 0.0, arm.L2, 0.0) * se3_dh(-math.pi / 2, 0.0,
                                                                         arm.L3, 0.0)
    j1 = model.addJoint(0, pin.JointModelRZ(), A1, "joint1")
    # c.o.g. 4 (table C.5 with d = 0, see docs/theory.md §3.3): moves with q1 only
    model.appendBodyToJoint(j1, pin.Inertia(arm.m4, np.array([arm.l / 2, 0.0, 0.0]),
                                            np.zeros((3, 3))), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), F2, "joint2")
    # c.o.g. 1-3 (tables C.2-C.4): row 3 with (a, d = l, theta = q2 + offset)
    for mass, dist, offset in ((arm.m1, arm.L1 / 2, 0.0), (arm.m2, arm.n, arm.gamma / 2),
                               (arm.m3, arm.r, arm.delta)):
        c = np.array([dist * math.cos(offset), dist * math.sin(offset), arm.l])
        model.appendBodyToJoint(j2, pin.Inertia(mass, c, np.zeros((3, 3))), pin.SE3.Identity())
    model.gravity = pin.Motion(np.array(arm.gravity_vector), np.zeros(3))
    return model, j2, tip


def pin_terms(model, q, qd):
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T  # crba may fill only the upper triangle
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    h = pin.nonLinearEffects(model, data, q, qd).copy() - g  # C(q, qd) qd
    return M, h, g


def random_symmetric_inertia(rng):
    """A physically valid inertia tensor (principal moments obey the triangle inequality)."""
    a, b, c = rng.uniform(1e-3, 5e-3, size=3)
    moments = np.array([b + c, a + c, a + b])  # of a body with second moments a, b, c
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q @ np.diag(moments) @ Q.T


def random_simulation_arm(rng):
    I1 = random_symmetric_inertia(rng)
    I2 = random_symmetric_inertia(rng)
    return SimulationArm(
        l=rng.uniform(0.02, 0.2), L=rng.uniform(0.3, 1.0), l1cz=rng.uniform(-0.1, 0.1),
        l2cx=rng.uniform(0.0, 0.8), l2cy=rng.uniform(-0.9, 0.9), m1=rng.uniform(0.2, 2.0),
        m2=rng.uniform(0.5, 3.0),
        I1xx=I1[0, 0], I1yy=I1[1, 1], I1zz=I1[2, 2], I1xy=I1[0, 1], I1xz=I1[0, 2], I1yz=I1[1, 2],
        I2xx=I2[0, 0], I2yy=I2[1, 1], I2zz=I2[2, 2], I2xy=I2[0, 1], I2xz=I2[0, 2], I2yz=I2[1, 2],
        gravity_vector=tuple(rng.normal(scale=5.0, size=3)),
    )


def sim_arms():
    rng = np.random.default_rng(21)
    return [SimulationArm()] + [random_simulation_arm(rng) for _ in range(3)]


@pytest.mark.parametrize("arm", sim_arms(), ids=["tableB2", "random1", "random2", "random3"])
def test_simulation_arm_dynamics_equal_pinocchio(arm):
    # thesis (B.14), (B.16), (B.17), (B.19); random arms exercise the products-of-inertia terms
    model, j2, F2 = build_simulation_arm(arm)
    rng = np.random.default_rng(22)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, size=2)
        qd = rng.normal(scale=2.0, size=2)
        M, h, g = pin_terms(model, q, qd)
        scale = np.abs(M).max()
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=TOL * scale)
        np.testing.assert_allclose(arm.velocity_product(q, qd), h, rtol=0,
                                   atol=TOL * scale * (1 + qd @ qd))
        np.testing.assert_allclose(arm.gravity(q), g, rtol=0, atol=TOL * (1 + np.abs(g).max()))
        # kinematics and the geometric Jacobian (B.14), tip = frame 2
        data = model.createData()
        pin.forwardKinematics(model, data, q)
        oMtip = data.oMi[j2] * F2
        np.testing.assert_allclose(arm.forward_kinematics(q), oMtip.translation, atol=1e-12)
        np.testing.assert_allclose(arm.end_effector_rotation(q), oMtip.rotation, atol=1e-12)
        pin.computeJointJacobians(model, data, q)
        Jj = pin.getJointJacobian(model, data, j2, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        # shift the joint-origin velocity to the tip: v_tip = v_j + w x (p_tip - p_j)
        r = oMtip.translation - data.oMi[j2].translation
        J_tip = np.vstack([Jj[:3] - np.cross(r, Jj[3:].T).T, Jj[3:]])
        np.testing.assert_allclose(arm.geometric_jacobian(q), J_tip, atol=1e-12)


def test_laboratory_arm_point_mass_dynamics_equal_pinocchio():
    # thesis (C.1)-(C.3), (C.11)-(C.13); M and C from point masses (assumption)
    for arm in (LaboratoryArm(), LaboratoryArm(gravity_vector=(2.0, -3.0, 9.0))):
        model, j2, tip = build_laboratory_arm(arm)
        rng = np.random.default_rng(23)
        for _ in range(10):
            q = rng.uniform(-math.pi, math.pi, size=2)
            qd = rng.normal(scale=2.0, size=2)
            M, h, g = pin_terms(model, q, qd)
            scale = np.abs(M).max()
            np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=TOL * scale)
            np.testing.assert_allclose(arm.velocity_product(q, qd), h, rtol=0,
                                       atol=TOL * scale * (1 + qd @ qd))
            np.testing.assert_allclose(arm.gravity(q), g, rtol=0,
                                       atol=TOL * (1 + np.abs(g).max()))
            data = model.createData()
            pin.forwardKinematics(model, data, q)
            oMtip = data.oMi[j2] * tip
            np.testing.assert_allclose(arm.forward_kinematics(q), oMtip.translation, atol=1e-12)
            np.testing.assert_allclose(arm.end_effector_rotation(q), oMtip.rotation, atol=1e-12)
