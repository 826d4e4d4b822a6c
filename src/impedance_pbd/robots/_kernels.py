"""Compiled (numba) scalar kernels of the 2-DOF arms, dispatched by arm id.

These are the hot-loop versions of the plain numpy models in this package and
are tested against them.  Every kernel takes the arm id (``Robot.arm_id``), the
arm's flat parameter vector (``Robot.kernel_params()``, float64) and the joint
coordinates as scalars, and returns a tuple of scalars, so that a simulation
step allocates nothing.

Adding a third 2-DOF arm means adding its kernels here and one ``elif`` branch
to each dispatcher; the controllers and the simulator call only the
dispatchers.

Kernel contract (all SI):

``kinematics(arm, prm, q1, q2) -> (x, y, z, J00, J01, J10, J11, J20, J21)``
    end-effector position (m) and translational Jacobian ``J[i, j] = dx_i/dq_j``.
``dynamics(arm, prm, q1, q2, qd1, qd2) -> (M11, M12, M22, h1, h2)``
    link inertia matrix (symmetric, kg m^2) and ``h = C(q, qd) qd`` (N m).
``gravity(arm, prm, q1, q2) -> (g1, g2)``
    gravity torque ``g = (dV/dq)^T`` (N m).
``gravity_jacobian(arm, prm, q1, q2) -> (G11, G12, G21, G22)``
    ``G[i, j] = dg_i/dq_j`` (N m / rad), the Hessian of the potential.
"""

from __future__ import annotations

import math

from numba import njit

SIM_ARM = 0
LAB_ARM = 1

# ---------------------------------------------------------------------------
# Simulation arm (thesis appendix B).  Parameter vector layout:
#   0 l, 1 L, 2 l1cz, 3 l2cx, 4 l2cy, 5 m1, 6 m2, 7 I1yy, 8 I2xx, 9 I2yy,
#   10 I2zz, 11 gx, 12 gy, 13 gz   (gravity acceleration vector, base frame)
# Products of inertia are zero (table B.2).  Centres of gravity: link 1 at
# l1cz*z1, link 2 at o2 - l2cx*x2 - l2cy*y2 (SPEC 3.2, verified with sympy).
# ---------------------------------------------------------------------------
SIM_ARM_NPARAM = 14


@njit(cache=True, fastmath=False)
def sim_arm_kinematics(prm, q1, q2):
    """FK (B.3)-(B.5) and translational Jacobian, rows 1-3 of (B.14)."""
    l = prm[0]
    L = prm[1]
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    x = L * c1 * c2 - l * s1
    y = L * s1 * c2 + l * c1
    z = -L * s2
    return (x, y, z,
            -L * s1 * c2 - l * c1, -L * c1 * s2,
            L * c1 * c2 - l * s1, -L * s1 * s2,
            0.0, -L * c2)


@njit(cache=True, fastmath=False)
def sim_arm_dynamics(prm, q1, q2, qd1, qd2):
    """M(q) (B.16) and C(q, qd) qd from the Christoffel symbols (B.17)."""
    l = prm[0]
    L = prm[1]
    l1cz = prm[2]
    a = L - prm[3]
    b = prm[4]
    m1 = prm[5]
    m2 = prm[6]
    I1yy = prm[7]
    I2xx = prm[8]
    I2yy = prm[9]
    I2zz = prm[10]
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    rho2 = a * c2 + b * s2
    drho2 = -a * s2 + b * c2
    m11 = m1 * l1cz * l1cz + I1yy + m2 * (l * l + rho2 * rho2) + I2xx * s2 * s2 + I2yy * c2 * c2
    m12 = m2 * l * (a * s2 - b * c2)
    m22 = m2 * (a * a + b * b) + I2zz
    dm11 = 2.0 * m2 * rho2 * drho2 + 2.0 * (I2xx - I2yy) * s2 * c2  # dm11/dq2
    dm12 = m2 * l * (a * c2 + b * s2)  # dm12/dq2
    # c121 = c211 = dm11/2, c112 = -dm11/2, c221 = dm12 (B.17)
    h1 = dm11 * qd1 * qd2 + dm12 * qd2 * qd2
    h2 = -0.5 * dm11 * qd1 * qd1
    return m11, m12, m22, h1, h2


@njit(cache=True, fastmath=False)
def _sim_arm_cog_derivs(prm, q1, q2):
    l = prm[0]
    L = prm[1]
    l1cz = prm[2]
    a = L - prm[3]
    b = prm[4]
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    # d r1 / d q1 (r1 = l1cz [-s1, c1, 0])
    r1_1 = (-l1cz * c1, -l1cz * s1, 0.0)
    # r2 = [a c1 c2 - l s1 + b c1 s2, a s1 c2 + l c1 + b s1 s2, -a s2 + b c2]
    r2_1 = (-a * s1 * c2 - l * c1 - b * s1 * s2, a * c1 * c2 - l * s1 + b * c1 * s2, 0.0)
    r2_2 = (-a * c1 * s2 + b * c1 * c2, -a * s1 * s2 + b * s1 * c2, -a * c2 - b * s2)
    return r1_1, r2_1, r2_2


@njit(cache=True, fastmath=False)
def sim_arm_gravity(prm, q1, q2):
    """g(q) = -sum m_i (d r_i/dq)^T g_vec; equals (B.19) for g_vec = (0, -g, 0)."""
    m1 = prm[5]
    m2 = prm[6]
    gx = prm[11]
    gy = prm[12]
    gz = prm[13]
    r1_1, r2_1, r2_2 = _sim_arm_cog_derivs(prm, q1, q2)
    g1 = -m1 * (r1_1[0] * gx + r1_1[1] * gy + r1_1[2] * gz) - m2 * (
        r2_1[0] * gx + r2_1[1] * gy + r2_1[2] * gz)
    g2 = -m2 * (r2_2[0] * gx + r2_2[1] * gy + r2_2[2] * gz)
    return g1, g2


@njit(cache=True, fastmath=False)
def sim_arm_gravity_jacobian(prm, q1, q2):
    """dg/dq of :func:`sim_arm_gravity` (second derivatives of the c.o.g.)."""
    l = prm[0]
    L = prm[1]
    l1cz = prm[2]
    a = L - prm[3]
    b = prm[4]
    m1 = prm[5]
    m2 = prm[6]
    gx = prm[11]
    gy = prm[12]
    gz = prm[13]
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    # second derivatives of r1 (only d2/dq1^2) and r2
    r1_11 = (l1cz * s1, -l1cz * c1, 0.0)
    r2_11 = (-a * c1 * c2 + l * s1 - b * c1 * s2, -a * s1 * c2 - l * c1 - b * s1 * s2, 0.0)
    r2_12 = (a * s1 * s2 - b * s1 * c2, -a * c1 * s2 + b * c1 * c2, 0.0)
    r2_22 = (-a * c1 * c2 - b * c1 * s2, -a * s1 * c2 - b * s1 * s2, a * s2 - b * c2)
    G11 = -m1 * (r1_11[0] * gx + r1_11[1] * gy + r1_11[2] * gz) - m2 * (
        r2_11[0] * gx + r2_11[1] * gy + r2_11[2] * gz)
    G12 = -m2 * (r2_12[0] * gx + r2_12[1] * gy + r2_12[2] * gz)
    G22 = -m2 * (r2_22[0] * gx + r2_22[1] * gy + r2_22[2] * gz)
    return G11, G12, G12, G22


# ---------------------------------------------------------------------------
# Laboratory arm (thesis appendix C).  Every point of interest (the tip and the
# four centres of gravity (C.11)) has the generic form
#   r = [rho c1 C - lam s1 + kap c1,  -rho S,  -rho s1 C - lam c1 - kap s1],
#   C = cos(q2 + phi), S = sin(q2 + phi),
# the tip with rho = sqrt(a^2 + b^2), phi = atan2(-a, b), lam = l, kap = 0
# ((C.1)-(C.3) with a s2 + b c2 = rho cos(q2 + phi)).
# Parameter vector layout:
#   0 l, 1 rho_tip, 2 phi_tip, 3 gx, 4 gy, 5 gz, then for each of the 4 point
#   masses i (offset 6 + 5 i): m, rho, phi, lam, kap.
# The thesis gives no inertia matrix for this arm: M(q) and C are built from
# the four masses as point masses at their c.o.g. (an assumption).
# ---------------------------------------------------------------------------
LAB_ARM_NMASS = 4
LAB_ARM_NPARAM = 6 + 5 * LAB_ARM_NMASS


@njit(cache=True, fastmath=False)
def _generic_point(rho, phi, lam, kap, q1, q2):
    """Position, first and second derivatives of the generic point."""
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    C = math.cos(q2 + phi)
    S = math.sin(q2 + phi)
    r = (rho * c1 * C - lam * s1 + kap * c1, -rho * S, -rho * s1 * C - lam * c1 - kap * s1)
    r_1 = (-rho * s1 * C - lam * c1 - kap * s1, 0.0, -rho * c1 * C + lam * s1 - kap * c1)
    r_2 = (-rho * c1 * S, -rho * C, rho * s1 * S)
    r_11 = (-rho * c1 * C + lam * s1 - kap * c1, 0.0, rho * s1 * C + lam * c1 + kap * s1)
    r_12 = (rho * s1 * S, 0.0, rho * c1 * S)
    r_22 = (-rho * c1 * C, rho * S, rho * s1 * C)
    return r, r_1, r_2, r_11, r_12, r_22


@njit(cache=True, fastmath=False)
def lab_arm_kinematics(prm, q1, q2):
    """FK (C.1)-(C.3) and Jacobian (C.10)."""
    r, r_1, r_2, _, _, _ = _generic_point(prm[1], prm[2], prm[0], 0.0, q1, q2)
    return (r[0], r[1], r[2], r_1[0], r_2[0], r_1[1], r_2[1], r_1[2], r_2[2])


@njit(cache=True, fastmath=False)
def lab_arm_dynamics(prm, q1, q2, qd1, qd2):
    """Point-mass M = sum m J_i^T J_i and h = sum m J_i^T (d2 r_i/dq2 : qd qd)."""
    m11 = 0.0
    m12 = 0.0
    m22 = 0.0
    h1 = 0.0
    h2 = 0.0
    for i in range(LAB_ARM_NMASS):
        o = 6 + 5 * i
        m = prm[o]
        _, r_1, r_2, r_11, r_12, r_22 = _generic_point(prm[o + 1], prm[o + 2], prm[o + 3],
                                                       prm[o + 4], q1, q2)
        acc0 = r_11[0] * qd1 * qd1 + 2.0 * r_12[0] * qd1 * qd2 + r_22[0] * qd2 * qd2
        acc1 = r_11[1] * qd1 * qd1 + 2.0 * r_12[1] * qd1 * qd2 + r_22[1] * qd2 * qd2
        acc2 = r_11[2] * qd1 * qd1 + 2.0 * r_12[2] * qd1 * qd2 + r_22[2] * qd2 * qd2
        m11 += m * (r_1[0] * r_1[0] + r_1[1] * r_1[1] + r_1[2] * r_1[2])
        m12 += m * (r_1[0] * r_2[0] + r_1[1] * r_2[1] + r_1[2] * r_2[2])
        m22 += m * (r_2[0] * r_2[0] + r_2[1] * r_2[1] + r_2[2] * r_2[2])
        h1 += m * (r_1[0] * acc0 + r_1[1] * acc1 + r_1[2] * acc2)
        h2 += m * (r_2[0] * acc0 + r_2[1] * acc1 + r_2[2] * acc2)
    return m11, m12, m22, h1, h2


@njit(cache=True, fastmath=False)
def lab_arm_gravity(prm, q1, q2):
    """g(q) = -sum m_i (d r_i/dq)^T g_vec; equals (C.13) for g_vec = (0, 0, +g)."""
    gx = prm[3]
    gy = prm[4]
    gz = prm[5]
    g1 = 0.0
    g2 = 0.0
    for i in range(LAB_ARM_NMASS):
        o = 6 + 5 * i
        m = prm[o]
        _, r_1, r_2, _, _, _ = _generic_point(prm[o + 1], prm[o + 2], prm[o + 3], prm[o + 4],
                                              q1, q2)
        g1 -= m * (r_1[0] * gx + r_1[1] * gy + r_1[2] * gz)
        g2 -= m * (r_2[0] * gx + r_2[1] * gy + r_2[2] * gz)
    return g1, g2


@njit(cache=True, fastmath=False)
def lab_arm_gravity_jacobian(prm, q1, q2):
    """dg/dq of :func:`lab_arm_gravity`."""
    gx = prm[3]
    gy = prm[4]
    gz = prm[5]
    G11 = 0.0
    G12 = 0.0
    G22 = 0.0
    for i in range(LAB_ARM_NMASS):
        o = 6 + 5 * i
        m = prm[o]
        _, _, _, r_11, r_12, r_22 = _generic_point(prm[o + 1], prm[o + 2], prm[o + 3],
                                                   prm[o + 4], q1, q2)
        G11 -= m * (r_11[0] * gx + r_11[1] * gy + r_11[2] * gz)
        G12 -= m * (r_12[0] * gx + r_12[1] * gy + r_12[2] * gz)
        G22 -= m * (r_22[0] * gx + r_22[1] * gy + r_22[2] * gz)
    return G11, G12, G12, G22


# ---------------------------------------------------------------------------
# Dispatchers
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def kinematics(arm, prm, q1, q2):
    """Dispatch to the arm's forward kinematics and translational Jacobian."""
    if arm == SIM_ARM:
        return sim_arm_kinematics(prm, q1, q2)
    return lab_arm_kinematics(prm, q1, q2)


@njit(cache=True, fastmath=False)
def dynamics(arm, prm, q1, q2, qd1, qd2):
    """Dispatch to the arm's M(q) and C(q, qd) qd."""
    if arm == SIM_ARM:
        return sim_arm_dynamics(prm, q1, q2, qd1, qd2)
    return lab_arm_dynamics(prm, q1, q2, qd1, qd2)


@njit(cache=True, fastmath=False)
def gravity(arm, prm, q1, q2):
    """Dispatch to the arm's gravity torque."""
    if arm == SIM_ARM:
        return sim_arm_gravity(prm, q1, q2)
    return lab_arm_gravity(prm, q1, q2)


@njit(cache=True, fastmath=False)
def gravity_jacobian(arm, prm, q1, q2):
    """Dispatch to the arm's gravity-torque Jacobian dg/dq."""
    if arm == SIM_ARM:
        return sim_arm_gravity_jacobian(prm, q1, q2)
    return lab_arm_gravity_jacobian(prm, q1, q2)
