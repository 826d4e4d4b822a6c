"""Robot models of appendices B and C: kinematics, dynamics, compiled kernels."""

import math

import numpy as np
import pytest

from impedance_pbd import InputError
from impedance_pbd.robots import LaboratoryArm, Robot, SimulationArm, get_robot
from impedance_pbd.robots import _kernels as K

G = 9.81
ARMS = [SimulationArm(), LaboratoryArm()]
IDS = ["sim", "lab"]


def random_q(rng, n):
    return rng.uniform(-math.pi, math.pi, size=(n, 2))


def dh(theta, d, a, alpha):
    """A_i = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha) (docs/theory.md §3.2)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def fd(fun, q, h=1e-6):
    """Central differences of fun at q along each coordinate, stacked on the last axis."""
    q = np.asarray(q, dtype=float)
    cols = []
    for i in range(q.size):
        e = np.zeros_like(q)
        e[i] = h
        cols.append((np.asarray(fun(q + e)) - np.asarray(fun(q - e))) / (2 * h))
    return np.stack(cols, axis=-1)


def wrap(angle):
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


# ---------------------------------------------------------------------------
# interface-level properties, both arms
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_jacobian_is_derivative_of_forward_kinematics(arm):
    rng = np.random.default_rng(1)
    for q in random_q(rng, 20):
        np.testing.assert_allclose(arm.jacobian(q), fd(arm.forward_kinematics, q),
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_inverse_kinematics_recovers_q_on_both_branches(arm):
    rng = np.random.default_rng(2)
    n_checked = {1: 0, 2: 0}
    for q in random_q(rng, 200):
        if isinstance(arm, SimulationArm):
            margin = abs(math.cos(q[1]))  # branches meet at L c2 = 0
        else:
            margin = abs(arm.a * math.sin(q[1]) + arm.b * math.cos(q[1])) / math.hypot(arm.a, arm.b)
        if margin < 0.05:
            continue
        x = arm.forward_kinematics(q)
        own = arm.branch_of(q)
        other = 3 - own
        np.testing.assert_allclose(wrap(arm.inverse_kinematics(x, own) - q), 0.0, atol=1e-10)
        q_other = arm.inverse_kinematics(x, other)
        assert arm.branch_of(q_other) == other
        np.testing.assert_allclose(arm.forward_kinematics(q_other), x, atol=1e-12)
        assert np.max(np.abs(wrap(q_other - q))) > 1e-3  # a genuinely different solution
        n_checked[own] += 1
    assert min(n_checked.values()) > 30


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_workspace_is_the_sphere_of_the_closed_forms(arm):
    # (B.6)/(C.6): |x|^2 = L^2 + l^2 (sim), a^2 + b^2 + l^2 (lab)
    rng = np.random.default_rng(3)
    for q in random_q(rng, 10):
        assert np.linalg.norm(arm.forward_kinematics(q)) == pytest.approx(arm.workspace_radius,
                                                                           rel=1e-14)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_inverse_kinematics_rejects_unreachable_points(arm):
    x = arm.forward_kinematics([0.4, 0.3])
    with pytest.raises(InputError, match="workspace"):
        arm.inverse_kinematics(1.05 * x)  # off the sphere
    with pytest.raises(InputError, match="unreachable"):
        arm.inverse_kinematics([0.0, 0.0, 0.0])  # inside the l-cylinder
    with pytest.raises(InputError, match="branch"):
        arm.inverse_kinematics(x, branch=3)
    with pytest.raises(InputError, match="shape"):
        arm.inverse_kinematics(x[:2])
    # a point 1e-8 m off the surface is accepted with the default 1e-6 m tolerance
    q = arm.inverse_kinematics(x * (1 + 1e-8))
    np.testing.assert_allclose(q, [0.4, 0.3], atol=1e-6)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_mass_matrix_symmetric_positive_definite(arm):
    # Property 4.1
    rng = np.random.default_rng(4)
    for q in random_q(rng, 50):
        M = arm.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_mass_matrix_derivatives_match_finite_differences(arm):
    rng = np.random.default_rng(5)
    for q in random_q(rng, 10):
        dM = arm.mass_matrix_derivatives(q)  # dM[i] = dM/dq_i
        np.testing.assert_allclose(np.moveaxis(fd(arm.mass_matrix, q), -1, 0), dM,
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_mdot_minus_2c_is_skew_symmetric(arm):
    # Property 4.2, with Mdot = dM/dt along qd by central differences
    rng = np.random.default_rng(6)
    h = 1e-6
    for q, qd in zip(random_q(rng, 20), rng.normal(scale=2.0, size=(20, 2)), strict=True):
        Mdot = (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2 * h)
        N = Mdot - 2.0 * arm.coriolis_matrix(q, qd)
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-8)
        z = rng.normal(size=2)
        assert abs(z @ N @ z) < 1e-8


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_coriolis_from_lagrange_equations(arm):
    # C qd = d/dt(dT/dqd) - M qdd - dT/dq with T = qd^T M qd / 2 (Euler-Lagrange, q-terms only):
    # (C qd)_k = sum_j (dM_kj/dt) qd_j - 1/2 qd^T (dM/dq_k) qd
    rng = np.random.default_rng(7)
    for q, qd in zip(random_q(rng, 10), rng.normal(size=(10, 2)), strict=True):
        dM = np.moveaxis(fd(arm.mass_matrix, q), -1, 0)
        Mdot = np.einsum("iab,i->ab", dM, qd)
        expected = Mdot @ qd - 0.5 * np.einsum("a,kab,b->k", qd, dM, qd)
        np.testing.assert_allclose(arm.velocity_product(q, qd), expected, rtol=0, atol=1e-8)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_gravity_is_gradient_of_potential(arm):
    # g(q) = (dV_g/dq)^T (thesis (4.1)); gravity_jacobian = dg/dq
    rng = np.random.default_rng(8)
    for q in random_q(rng, 20):
        np.testing.assert_allclose(arm.gravity(q), fd(arm.potential_energy, q), rtol=0, atol=1e-7)
        np.testing.assert_allclose(arm.gravity_jacobian(q), fd(arm.gravity, q), rtol=0, atol=1e-7)
        G_ = arm.gravity_jacobian(q)
        np.testing.assert_allclose(G_, G_.T, atol=1e-14)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_cog_derivatives_match_finite_differences(arm):
    rng = np.random.default_rng(9)
    q = random_q(rng, 1)[0]
    np.testing.assert_allclose(arm.cog_jacobians(q), fd(arm.cog_positions, q), atol=1e-9)
    np.testing.assert_allclose(arm.cog_hessians(q), fd(arm.cog_jacobians, q), atol=1e-9)
    assert arm.cog_positions(q).shape == (arm.n_bodies, 3)


@pytest.mark.parametrize("arm_cls", [SimulationArm, LaboratoryArm], ids=IDS)
def test_gravity_follows_the_gravity_vector(arm_cls):
    # docs/theory.md §3.2/3.3 the gravity direction is a parameter; flipping it flips g
    rng = np.random.default_rng(10)
    down = arm_cls()
    up = arm_cls(gravity_vector=tuple(-np.array(down.gravity_vector)))
    sideways = arm_cls(gravity_vector=(G, 0.0, 0.0))
    for q in random_q(rng, 5):
        np.testing.assert_allclose(up.gravity(q), -down.gravity(q), rtol=1e-15)
        # independent: g = -sum m_b J_b^T g_vec
        Jc = sideways.cog_jacobians(q)
        expected = -sum(m * Jb.T @ np.array([G, 0, 0])
                        for m, Jb in zip(sideways.body_masses(), Jc, strict=True))
        np.testing.assert_allclose(sideways.gravity(q), expected, rtol=1e-13)


# ---------------------------------------------------------------------------
# simulation arm: the printed closed forms of appendix B, written out here
# ---------------------------------------------------------------------------


def printed_b_dynamics(p, q):
    """(B.16), (B.17) (expanded, as printed) and (B.19) for arm parameters p."""
    q1, q2 = q
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    m1, m2, L, l, l1cz, l2cx, l2cy = p.m1, p.m2, p.L, p.l, p.l1cz, p.l2cx, p.l2cy
    I1yy, I2xx, I2yy, I2zz = p.I1yy, p.I2xx, p.I2yy, p.I2zz
    I2xy = I2yx = p.I2xy
    I2xz = I2zx = p.I2xz
    I2yz = I2zy = p.I2yz
    m11 = (m1 * l1cz**2 + m2 * L**2 * c2**2 + m2 * l2cx**2 * c2**2 + m2 * l2cy**2
           + I2yy * c2**2 + I2xx + I1yy - m2 * l2cy**2 * c2**2 + m2 * l**2 - I2xx * c2**2
           - 2 * m2 * l2cx * L * c2**2 + 2 * m2 * l2cy * L * c2 * s2
           - 2 * m2 * l2cx * l2cy * c2 * s2
           + I2yx * s2 * c2 + I2xy * c2 * s2)
    m12 = -I2yz * c2 - I2xz * s2 + m2 * l * L * s2 - m2 * l * l2cx * s2 - m2 * l * l2cy * c2
    m21 = m2 * l * L * s2 - m2 * l * l2cx * s2 - m2 * l * l2cy * c2 - I2zx * s2 - I2zy * c2
    m22 = -2 * m2 * l2cx * L + m2 * L**2 + m2 * l2cx**2 + m2 * l2cy**2 + I2zz
    M = np.array([[m11, m12], [m21, m22]])
    S, Cc = math.sin(2 * q2), math.cos(2 * q2)
    c = np.zeros((2, 2, 2))  # c[i-1, j-1, k-1] = c_ijk
    c[0, 0, 1] = (0.5 * m2 * L**2 * S + 0.5 * m2 * l2cx**2 * S + 0.5 * I2yy * S
                  - 0.5 * m2 * l2cy**2 * S - 0.5 * I2xx * S - m2 * l2cx * L * S
                  - m2 * l2cy * L * Cc + m2 * l2cx * l2cy * Cc - 0.5 * I2yx * Cc - 0.5 * I2xy * Cc)
    c[0, 1, 0] = c[1, 0, 0] = -c[0, 0, 1]
    c[0, 1, 1] = -0.5 * I2zx * c2 + 0.5 * I2zy * s2 - 0.5 * I2yz * s2 + 0.5 * I2xz * c2
    c[1, 1, 0] = (I2yz * s2 - I2xz * c2 + m2 * l * L * c2 - m2 * l2cx * l * c2
                  + m2 * l2cy * l * s2)
    g = G
    g1 = -m1 * g * l1cz * s1 + m2 * g * (L * c1 * c2 - l * s1 - l2cx * c1 * c2 + l2cy * c1 * s2)
    g2 = -m2 * g * s1 * (L * s2 - l2cx * s2 - l2cy * c2)
    return M, c, np.array([g1, g2])


def test_simulation_arm_kinematics_equal_printed_b1_to_b14():
    arm = SimulationArm()
    L, l = 0.7, 0.05  # table B.2
    rng = np.random.default_rng(11)
    for q1, q2 in random_q(rng, 10):
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        # (B.1)-(B.2) from the DH table B.1
        T = dh(q1, 0.0, 0.0, -math.pi / 2) @ dh(q2, l, L, 0.0)
        T02 = np.array([[c1 * c2, -c1 * s2, -s1, L * c1 * c2 - l * s1],
                        [s1 * c2, -s1 * s2, c1, L * s1 * c2 + l * c1],
                        [-s2, -c2, 0, -L * s2], [0, 0, 0, 1]])
        np.testing.assert_allclose(T, T02, atol=1e-15)
        np.testing.assert_allclose(arm.link_transform([q1, q2]), T02, atol=1e-15)
        np.testing.assert_allclose(arm.end_effector_rotation([q1, q2]), T02[:3, :3], atol=1e-15)
        # (B.3)-(B.5)
        np.testing.assert_allclose(arm.forward_kinematics([q1, q2]),
                                   [L * c1 * c2 - l * s1, L * s1 * c2 + l * c1, -L * s2],
                                   atol=1e-15)
        # (B.11)-(B.13): J = [z0 x (o2 - o0), z1 x (o2 - o1); z0, z1]
        z0, z1 = np.array([0.0, 0, 1]), np.array([-s1, c1, 0])
        o2 = T02[:3, 3]
        J_geo = np.vstack([np.column_stack([np.cross(z0, o2), np.cross(z1, o2)]),
                           np.column_stack([z0, z1])])
        np.testing.assert_allclose(arm.geometric_jacobian([q1, q2]), J_geo, atol=1e-15)
        # (B.14) as printed
        B14 = np.array([[-L * s1 * c2 - l * c1, -L * c1 * s2], [L * c1 * c2 - l * s1, -L * s1 * s2],
                        [0, -L * c2], [0, -s1], [0, c1], [1, 0]])
        np.testing.assert_allclose(arm.geometric_jacobian([q1, q2]), B14, atol=1e-15)


def test_simulation_arm_angular_jacobian_from_rotation_derivative():
    # rows 4-6 of (B.14): omega_j = vee(dR/dq_j R^T)
    arm = SimulationArm()
    rng = np.random.default_rng(12)
    for q in random_q(rng, 5):
        R = arm.end_effector_rotation(q)
        dR = fd(arm.end_effector_rotation, q)
        for j in range(2):
            W = dR[:, :, j] @ R.T
            np.testing.assert_allclose(W, -W.T, atol=1e-9)
            np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]],
                                       arm.geometric_jacobian(q)[3:, j], atol=1e-9)


@pytest.mark.parametrize("products", [(0.0, 0.0, 0.0), (2e-4, -3e-4, 1.5e-4)],
                         ids=["tableB2", "products"])
def test_simulation_arm_dynamics_equal_printed_b16_b17_b19(products):
    I2xy, I2xz, I2yz = products
    arm = SimulationArm(I2xy=I2xy, I2xz=I2xz, I2yz=I2yz)
    rng = np.random.default_rng(13)
    for q in random_q(rng, 10):
        qd = rng.normal(size=2)
        M, c, g = printed_b_dynamics(arm, q)
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(arm.christoffel_symbols(q), c, rtol=1e-12, atol=1e-14)
        # the printed symbols follow from (B.16) by the convention (B.18)
        np.testing.assert_allclose(Robot.christoffel_symbols(arm, q), c, rtol=1e-12, atol=1e-14)
        # (B.18): (C qd)_k = sum_ij c_ijk qd_i qd_j
        np.testing.assert_allclose(arm.velocity_product(q, qd),
                                   np.einsum("ijk,i,j->k", c, qd, qd), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(arm.gravity(q), g, rtol=1e-12, atol=1e-12)


def test_simulation_arm_potential_is_m_g_y_cog():
    # docs/theory.md §3.2: (B.19) is the gradient of V = m1 g y_cog1 + m2 g y_cog2
# (gravity along -Y0)
    arm = SimulationArm()
    q1, q2 = 0.7, -1.1
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    y1 = 0.025 * c1
    y2 = (0.7 - 0.4667) * s1 * c2 + 0.05 * c1 + 0.803 * s1 * s2
    assert arm.potential_energy([q1, q2]) == pytest.approx(0.6 * G * y1 + 2.0 * G * y2, rel=1e-14)


def test_simulation_arm_parameters_table_b2():
    arm = SimulationArm()
    assert (arm.l, arm.L, arm.l1cz, arm.l2cx, arm.l2cy) == (0.05, 0.7, 0.025, 0.4667, 0.803)
    assert (arm.m1, arm.m2) == (0.6, 2.0)
    assert (arm.I1xx, arm.I1yy, arm.I1zz) == (0.00035, 0.00035, 0.0006375)
    assert (arm.I2xx, arm.I2yy, arm.I2zz) == (0.0031875, 0.0019125, 0.00105)
    np.testing.assert_array_equal(arm.joint_stiffness, [5000.0, 5000.0])
    np.testing.assert_array_equal(arm.rotor_inertia, [0.1592, 0.1592])
    assert arm.gravity_vector == (0.0, -G, 0.0)


# ---------------------------------------------------------------------------
# laboratory arm: appendix C
# ---------------------------------------------------------------------------


def lab_dh_chain(arm, q1, q2):
    """Table C.1 (five rows: a, alpha, d, theta)."""
    return (dh(0.0, 0.0, 0.0, -math.pi / 2) @ dh(q1, 0.0, 0.0, -math.pi / 2)
            @ dh(q2, arm.l, arm.L1, 0.0) @ dh(math.pi / 2 - arm.beta, 0.0, arm.L2, 0.0)
            @ dh(-math.pi / 2, 0.0, arm.L3, 0.0))


def test_laboratory_arm_kinematics_equal_dh_table_c1_and_c10():
    arm = LaboratoryArm()
    assert arm.a == pytest.approx(-0.22324, abs=1e-5)  # docs/theory.md §3.3
    assert arm.b == pytest.approx(0.57808, abs=1e-5)
    a, b, l = arm.a, arm.b, arm.l
    rng = np.random.default_rng(14)
    for q1, q2 in random_q(rng, 10):
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        T = lab_dh_chain(arm, q1, q2)
        np.testing.assert_allclose(arm.forward_kinematics([q1, q2]), T[:3, 3], atol=1e-15)
        np.testing.assert_allclose(arm.end_effector_rotation([q1, q2]), T[:3, :3], atol=1e-15)
        # (C.1)-(C.3) as printed
        np.testing.assert_allclose(arm.forward_kinematics([q1, q2]),
                                   [(a * s2 + b * c2) * c1 - l * s1, -b * s2 + a * c2,
                                    (-a * s2 - b * c2) * s1 - l * c1], atol=1e-15)
        # (C.10) as printed
        C10 = np.array([[-(a * s2 + b * c2) * s1 - l * c1, (a * c2 - b * s2) * c1],
                        [0.0, -b * c2 - a * s2],
                        [-(a * s2 + b * c2) * c1 + l * s1, (-a * c2 + b * s2) * s1]])
        np.testing.assert_allclose(arm.jacobian([q1, q2]), C10, atol=1e-15)


def test_laboratory_arm_cog_positions_equal_c11_and_tables_c2_c4():
    arm = LaboratoryArm()
    L1, l, n, r, gam, dl = arm.L1, arm.l, arm.n, arm.r, arm.gamma, arm.delta
    q1, q2 = 0.4, -0.9
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    C11 = np.array([
        [(L1 / 2) * c1 * c2 - l * s1, -(L1 / 2) * s2, -(L1 / 2) * s1 * c2 - l * c1],
        [n * c1 * math.cos(q2 + gam / 2) - l * s1, -n * math.sin(q2 + gam / 2),
         -n * s1 * math.cos(q2 + gam / 2) - l * c1],
        [r * c1 * math.cos(q2 + dl) - l * s1, -r * math.sin(q2 + dl),
         -r * s1 * math.cos(q2 + dl) - l * c1],
        [(l / 2) * c1, 0.0, -(l / 2) * s1],
    ])
    np.testing.assert_allclose(arm.cog_positions([q1, q2]), C11, atol=1e-15)
    # tables C.2-C.4: first two DH rows, row 3 replaced by (a, d = l, theta = q2 + offset)
    base = dh(0.0, 0.0, 0.0, -math.pi / 2) @ dh(q1, 0.0, 0.0, -math.pi / 2)
    for row, (a_, off) in enumerate([(L1 / 2, 0.0), (n, gam / 2), (r, dl)]):
        T = base @ dh(q2 + off, l, a_, 0.0)
        np.testing.assert_allclose(arm.cog_positions([q1, q2])[row], T[:3, 3], atol=1e-15)


def test_laboratory_arm_gravity_equals_printed_c13():
    arm = LaboratoryArm()
    m1, m2, m3, m4 = 0.33, 0.225, 0.59, 0.3  # appendix C
    L1, l, n, r, gam, dl = 0.4, 0.085, 0.463, 0.5455, 0.4785, 0.4532
    g = G
    rng = np.random.default_rng(15)
    for q1, q2 in random_q(rng, 10):
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        # (C.12)
        V = ((m1 * g * (L1 / 2) * c2 + m2 * g * n * math.cos(q2 + gam / 2)
              + m3 * g * r * math.cos(q2 + dl) + m4 * g * l / 2) * s1 + (m1 + m2 + m3) * g * l * c1)
        # (C.13)
        g1 = ((m1 * g * (L1 / 2) * c2 + m2 * g * n * math.cos(q2 + gam / 2)
               + m3 * g * r * math.cos(q2 + dl) + m4 * g * l / 2) * c1
              - (m1 + m2 + m3) * g * l * s1)
        g2 = -(m1 * g * (L1 / 2) * s2 + m2 * g * n * math.sin(q2 + gam / 2)
               + m3 * g * r * math.sin(q2 + dl)) * s1
        assert arm.potential_energy([q1, q2]) == pytest.approx(V, rel=1e-12, abs=1e-14)
        np.testing.assert_allclose(arm.gravity([q1, q2]), [g1, g2], rtol=1e-12, atol=1e-13)


def test_laboratory_arm_point_mass_inertia():
    # assumption: M = sum m_b J_b^T J_b; kinetic energy = sum m_b |v_b|^2 / 2
    arm = LaboratoryArm()
    rng = np.random.default_rng(16)
    q, qd = random_q(rng, 1)[0], rng.normal(size=2)
    h = 1e-6
    v = (arm.cog_positions(q + h * qd) - arm.cog_positions(q - h * qd)) / (2 * h)
    T = 0.5 * np.sum(arm.body_masses() * np.sum(v * v, axis=1))
    assert 0.5 * qd @ arm.mass_matrix(q) @ qd == pytest.approx(T, rel=1e-8)


def test_laboratory_arm_table_6_1_rotor_inertia():
    i_total = 66 * 101.5 / 31.5  # table 6.1
    assert i_total == pytest.approx(212.67, abs=5e-3)
    B = (34.5e-7 + 0.7e-7) * i_total**2
    np.testing.assert_allclose(LaboratoryArm().rotor_inertia, [B, B], rtol=1e-4)


# ---------------------------------------------------------------------------
# compiled kernels == plain models
# ---------------------------------------------------------------------------


def _kernel_arms():
    lab_sideways = LaboratoryArm(gravity_vector=(1.0, -2.0, 9.0))
    sim_sideways = SimulationArm(gravity_vector=(3.0, 1.0, -9.0))
    return ARMS + [lab_sideways, sim_sideways]


@pytest.mark.parametrize("arm", _kernel_arms(), ids=IDS + ["lab-g", "sim-g"])
def test_kernels_equal_plain_models(arm):
    rng = np.random.default_rng(17)
    prm = arm.kernel_params()
    for q, qd in zip(random_q(rng, 25), rng.normal(scale=3.0, size=(25, 2)), strict=True):
        q1, q2 = float(q[0]), float(q[1])
        kin = np.array(K.kinematics(arm.arm_id, prm, q1, q2))
        np.testing.assert_allclose(kin[:3], arm.forward_kinematics(q), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(kin[3:].reshape(3, 2), arm.jacobian(q), rtol=1e-12, atol=1e-14)
        M11, M12, M22, h1, h2 = K.dynamics(arm.arm_id, prm, q1, q2, float(qd[0]), float(qd[1]))
        M = arm.mass_matrix(q)
        scale_M = np.abs(M).max()
        np.testing.assert_allclose([M11, M12, M22], [M[0, 0], M[0, 1], M[1, 1]],
                                   rtol=1e-12, atol=1e-12 * scale_M)
        h = arm.velocity_product(q, qd)
        np.testing.assert_allclose([h1, h2], h, rtol=1e-12, atol=1e-12 * scale_M * qd @ qd)
        g = arm.gravity(q)
        np.testing.assert_allclose(K.gravity(arm.arm_id, prm, q1, q2), g, rtol=1e-12,
                                   atol=1e-12 * np.abs(g).max())
        Gj = arm.gravity_jacobian(q)
        np.testing.assert_allclose(np.array(K.gravity_jacobian(arm.arm_id, prm, q1, q2)),
                                   Gj.ravel(), rtol=1e-12, atol=1e-12 * np.abs(Gj).max())


def test_kernel_params_refuse_products_of_inertia():
    with pytest.raises(InputError, match="products of inertia"):
        SimulationArm(I2xy=1e-4).kernel_params()


# ---------------------------------------------------------------------------
# input validation and the registry
# ---------------------------------------------------------------------------


def test_get_robot_and_validation():
    assert isinstance(get_robot("simulation"), SimulationArm)
    assert isinstance(get_robot("laboratory"), LaboratoryArm)
    with pytest.raises(InputError, match="unknown robot"):
        get_robot("puma")
    with pytest.raises(InputError, match="m2"):
        SimulationArm(m2=-1.0)
    with pytest.raises(InputError, match="joint_stiffness"):
        LaboratoryArm(joint_stiffness=np.array([1.0, 2.0, 3.0]))
    with pytest.raises(InputError, match="gravity_vector"):
        SimulationArm(gravity_vector=(0.0, float("nan"), 0.0))
    with pytest.raises(InputError, match="inertia tensor"):
        SimulationArm(I2xy=1.0)
    with pytest.raises(InputError, match="q"):
        SimulationArm().mass_matrix([0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="finite"):
        LaboratoryArm().gravity([0.1, float("inf")])
    arm = SimulationArm()
    with pytest.raises(ValueError):
        arm.joint_stiffness[0] = 1.0  # read-only: the dataclass is frozen


@pytest.mark.parametrize("arm", [SimulationArm(), LaboratoryArm()],
                         ids=["simulation", "laboratory"])
def test_tip_poses_are_the_per_sample_kinematics(arm):
    # the closed forms on arrays against forward_kinematics / end_effector_rotation (and the
    # interface's sample-by-sample default), to round-off
    q = np.random.default_rng(7).uniform(-3.0, 3.0, (257, 2))
    pos, rot = arm.tip_poses(q)
    assert pos.shape == (257, 3) and rot.shape == (257, 3, 3)
    np.testing.assert_allclose(pos, [arm.forward_kinematics(qk) for qk in q], rtol=0, atol=1e-15)
    np.testing.assert_allclose(rot, [arm.end_effector_rotation(qk) for qk in q], rtol=0,
                               atol=1e-15)
    p0, r0 = Robot.tip_poses(arm, q)
    np.testing.assert_array_equal(p0, [arm.forward_kinematics(qk) for qk in q])
    np.testing.assert_allclose(pos, p0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rot, r0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("nij,nik->njk", rot, rot),
                               np.broadcast_to(np.eye(3), rot.shape), atol=1e-14)
