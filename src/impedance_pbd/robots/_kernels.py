"""Compiled (numba) scalar kernels of the 2-DOF arms, dispatched by arm id.

These are the hot-loop versions of the plain numpy models in this package and
are tested against them.  Every kernel takes the arm id (``Robot.arm_id``), the
arm's flat parameter vector (``Robot.kernel_params()``, float64) and the joint
coordinates as scalars, and returns a tuple of scalars, so that a simulation
step allocates nothing.

Adding a third 2-DOF arm means adding its kernels here and one ``elif`` branch
to each dispatcher; the controllers and the simulator call only the
dispatchers.

Kernel contract (all SI; ``arm`` is the arm id and ``prm`` the arm's parameter vector,
in this package and in the controller and simulator kernels that pass them on):

``kinematics(arm, prm, q1, q2) -> (x, y, z, J00, J01, J10, J11, J20, J21)``
    end-effector position (m) and translational Jacobian ``J[i, j] = dx_i/dq_j``.
``dynamics(arm, prm, q1, q2, qd1, qd2) -> (M11, M12, M22, h1, h2)``
    link inertia matrix (symmetric, kg m^2) and ``h = C(q, qd) qd`` (N m).
``gravity(arm, prm, q1, q2) -> (g1, g2)``
    gravity torque ``g = (dV/dq)^T`` (N m).
``gravity_jacobian(arm, prm, q1, q2) -> (G11, G12, G21, G22)``
    ``G[i, j] = dg_i/dq_j`` (N m / rad), the Hessian of the potential.

Every kernel also exists in a ``*_cs`` form (``kinematics_cs(arm, prm, c1, s1,
c2, s2)``, ``dynamics_cs(arm, prm, c1, s1, c2, s2, qd1, qd2)``,
``gravity_cs``, ``gravity_jacobian_cs``) that takes ``cos q1, sin q1, cos q2,
sin q2`` instead of the angles, so that a caller evaluating several kernels at
one configuration computes the sines and cosines once; the angle forms call
the ``*_cs`` forms (one formula each).  :func:`sincos_near` gives the cosine
and sine of an angle close to one whose cosine and sine are known (angle
addition with a Taylor series of the small difference, exact to round-off),
which the simulator uses for the fixed-point iteration (5.10)-(5.11), whose
iterates differ from ``theta`` by milliradians.
"""

from __future__ import annotations

import math

from numba import njit

from impedance_pbd._flat import FlatLayout

SIM_ARM = 0
LAB_ARM = 1

# ---------------------------------------------------------------------------
# Simulation arm (thesis appendix B).  Parameter vector: SIM_ARM_LAYOUT, packed
# by SimulationArm.kernel_params and read by field below.  Products of inertia
# are zero (table B.2).  Centres of gravity: link 1 at l1cz*z1, link 2 at
# o2 - l2cx*x2 - l2cy*y2 (docs/theory.md §3.2, verified with sympy).
# ---------------------------------------------------------------------------
SIM_ARM_LAYOUT = FlatLayout("simulation arm", (
    ("l", 1, "offset l (table B.1), m"),
    ("L", 1, "link length L, m"),
    ("l1cz", 1, "link 1 centre of gravity along z1, m"),
    ("l2cx", 1, "link 2 centre of gravity, -x2 component, m"),
    ("l2cy", 1, "link 2 centre of gravity, -y2 component, m"),
    ("m1", 1, "link 1 mass, kg"),
    ("m2", 1, "link 2 mass, kg"),
    ("I1yy", 1, "link 1 inertia about y1, kg m^2"),
    ("I2xx", 1, "link 2 inertia about x2, kg m^2"),
    ("I2yy", 1, "link 2 inertia about y2, kg m^2"),
    ("I2zz", 1, "link 2 inertia about z2, kg m^2"),
    ("g", 3, "gravity acceleration vector (gx, gy, gz), base frame, m/s^2"),
))
SIM_ARM_NPARAM = SIM_ARM_LAYOUT.size
(SA_SMALL_L, SA_L, SA_L1CZ, SA_L2CX, SA_L2CY, SA_M1, SA_M2, SA_I1YY, SA_I2XX, SA_I2YY, SA_I2ZZ,
 SA_G) = SIM_ARM_LAYOUT.offsets(*(f.name for f in SIM_ARM_LAYOUT.fields))


# Angle addition with a short series: below _NEAR_SHORT the 5th-order sine and
# 6th-order 1 - cos leave truncation errors under |d|^7/7! < 5e-19 and
# |d|^8/8! < 1e-21, below _NEAR_LONG the 9th/10th-order series under
# |d|^11/11! < 2e-22 (absolute; under a hundredth of an ulp of the sines and
# cosines they are added to); beyond, libm.  In the thesis scenarios the
# simulator's angles mostly lie within 5e-3 rad of their base (the fixed-point
# iterates within |K^-1 g| < 3.5e-3 rad of theta on the thesis arm).
_NEAR_SHORT = 0.008
_NEAR_LONG = 0.05


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def sin_omc(d):
    """``(sin d, 1 - cos d)``: Taylor series for ``|d| < 0.05`` rad (truncation
    errors under 5e-19, see ``_NEAR_SHORT``), libm beyond."""
    ad = abs(d)
    if ad < _NEAR_SHORT:
        d2 = d * d
        d4 = d2 * d2
        sd = d + (d * d2) * (-1.0 / 6.0 + d2 * (1.0 / 120.0))
        omc = 0.5 * d2 + d4 * (-1.0 / 24.0 + d2 * (1.0 / 720.0))
    elif ad < _NEAR_LONG:
        d2 = d * d
        d4 = d2 * d2
        sd = d + (d * d2) * ((-1.0 / 6.0 + d2 * (1.0 / 120.0))
                             + d4 * (-1.0 / 5040.0 + d2 * (1.0 / 362880.0)))
        omc = 0.5 * d2 + d4 * ((-1.0 / 24.0 + d2 * (1.0 / 720.0))
                               + d4 * (-1.0 / 40320.0 + d2 * (1.0 / 3628800.0)))
    else:
        sd = math.sin(d)
        omc = 1.0 - math.cos(d)
    return sd, omc


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def sincos_near(q, qb, cb, sb):
    """``(cos q, sin q)`` from ``cb = cos qb``, ``sb = sin qb`` of a nearby angle.

    ``sin(qb + d) = sb + (cb sin d - sb (1 - cos d))`` and
    ``cos(qb + d) = cb - (sb sin d + cb (1 - cos d))`` with ``d = q - qb`` and
    Taylor series of ``sin d`` and ``1 - cos d`` (:func:`sin_omc`);
    mathematically ``cos q`` and ``sin q``, equal to libm's to an ulp or so.
    ``q == qb`` returns ``(cb, sb)`` exactly; ``|q - qb| >= 0.05`` rad falls
    back to libm.
    """
    d = q - qb
    if abs(d) >= _NEAR_LONG:
        return math.cos(q), math.sin(q)
    sd, omc = sin_omc(d)
    return cb - (sb * sd + cb * omc), sb + (cb * sd - sb * omc)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def sim_arm_kinematics_cs(prm, c1, s1, c2, s2):
    """:func:`sim_arm_kinematics` from ``cos/sin`` of the joint angles."""
    l = prm[SA_SMALL_L]
    L = prm[SA_L]
    x = L * c1 * c2 - l * s1
    y = L * s1 * c2 + l * c1
    z = -L * s2
    return (x, y, z,
            -L * s1 * c2 - l * c1, -L * c1 * s2,
            L * c1 * c2 - l * s1, -L * s1 * s2,
            0.0, -L * c2)


@njit(cache=True, fastmath=False)
def sim_arm_kinematics(prm, q1, q2):
    """FK (B.3)-(B.5) and translational Jacobian, rows 1-3 of (B.14)."""
    return sim_arm_kinematics_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2))


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def sim_arm_dynamics_cs(prm, c1, s1, c2, s2, qd1, qd2):
    """:func:`sim_arm_dynamics` from ``cos/sin`` of the joint angles."""
    l = prm[SA_SMALL_L]
    L = prm[SA_L]
    l1cz = prm[SA_L1CZ]
    a = L - prm[SA_L2CX]
    b = prm[SA_L2CY]
    m1 = prm[SA_M1]
    m2 = prm[SA_M2]
    I1yy = prm[SA_I1YY]
    I2xx = prm[SA_I2XX]
    I2yy = prm[SA_I2YY]
    I2zz = prm[SA_I2ZZ]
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
def sim_arm_dynamics(prm, q1, q2, qd1, qd2):
    """M(q) (B.16) and C(q, qd) qd from the Christoffel symbols (B.17)."""
    return sim_arm_dynamics_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2),
                               qd1, qd2)


# Gravity of the simulation arm.  With the c.o.g. r1 = l1cz (-s1, c1, 0) and
# r2 = (c1 P - l s1, s1 P + l c1, Qn), P = a c2 + b s2, Qn = -a s2 + b c2
# (a = L - l2cx, b = l2cy), and u = c1 gx + s1 gy, w = s1 gx - c1 gy:
#   g = -sum m_i (d r_i/dq)^T g_vec
#     = ((m1 l1cz + m2 l) u + m2 P w,  m2 (gz P - Qn u)),
# which is (B.19) for g_vec = (0, -g, 0); and dg/dq (du/dq1 = -w, dw/dq1 = u,
# dP/dq2 = Qn, dQn/dq2 = -P):
#   G11 = m2 P u - (m1 l1cz + m2 l) w,  G12 = G21 = m2 Qn w,  G22 = m2 (P u + gz Qn).


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def sim_arm_gravity_cs(prm, c1, s1, c2, s2):
    """:func:`sim_arm_gravity` from ``cos/sin`` of the joint angles."""
    a = prm[SA_L] - prm[SA_L2CX]
    b = prm[SA_L2CY]
    m2 = prm[SA_M2]
    gx = prm[SA_G]
    gy = prm[SA_G + 1]
    u = c1 * gx + s1 * gy
    w = s1 * gx - c1 * gy
    P = a * c2 + b * s2
    Qn = b * c2 - a * s2
    return ((prm[SA_M1] * prm[SA_L1CZ] + m2 * prm[SA_SMALL_L]) * u + (m2 * P) * w,
            m2 * (prm[SA_G + 2] * P - Qn * u))


@njit(cache=True, fastmath=False)
def sim_arm_gravity(prm, q1, q2):
    """g(q) = -sum m_i (d r_i/dq)^T g_vec; equals (B.19) for g_vec = (0, -g, 0)."""
    return sim_arm_gravity_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2))


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def sim_arm_gravity_jacobian_cs(prm, c1, s1, c2, s2):
    """:func:`sim_arm_gravity_jacobian` from ``cos/sin`` of the joint angles."""
    a = prm[SA_L] - prm[SA_L2CX]
    b = prm[SA_L2CY]
    m2 = prm[SA_M2]
    gx = prm[SA_G]
    gy = prm[SA_G + 1]
    u = c1 * gx + s1 * gy
    w = s1 * gx - c1 * gy
    P = a * c2 + b * s2
    Qn = b * c2 - a * s2
    G12 = (m2 * Qn) * w
    return ((m2 * P) * u - (prm[SA_M1] * prm[SA_L1CZ] + m2 * prm[SA_SMALL_L]) * w, G12, G12,
            m2 * (P * u + prm[SA_G + 2] * Qn))


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def sim_arm_fixed_point_cs(prm, ik1, ik2, th1, th2, a1, a2, ca1, sa1, ca2, sa2, n):
    """The fixed-point iteration (5.10)-(5.11) ``q_hat <- theta - K^-1 g(q_hat)``
    from ``q_hat_0 = theta``, ``n`` steps, for the simulation arm.

    ``ik1, ik2`` = ``1/k1, 1/k2`` (rad / N m); ``a1, a2`` an angle pair near
    ``theta`` (a few hundredths of a radian at most, e.g. ``theta`` itself) with
    cosines and sines ``ca1, sa1, ca2, sa2``.  The iterates are carried as
    ``d = q_hat - a`` and the gravity terms ``u, w`` (functions of ``q1``) and
    ``P, Qn`` (of ``q2``) of :func:`sim_arm_gravity_cs`, which rotate with the
    angle like cosine and sine: ``u(a + d) = u(a) cos d - w(a) sin d``,
    ``w(a + d) = w(a) cos d + u(a) sin d``, ``P(a + d) = P(a) cos d + Qn(a) sin d``,
    ``Qn(a + d) = Qn(a) cos d - P(a) sin d`` (:func:`sin_omc`).  The same
    iterates as evaluating ``g`` at every ``q_hat``, to round-off, with a
    shorter dependency chain per step.

    Returns
    -------
    q1, q2 : float
        ``q_hat_n``, rad.
    c1, s1, c2, s2 : float
        Its cosines and sines.
    """
    gx = prm[SA_G]
    gy = prm[SA_G + 1]
    a = prm[SA_L] - prm[SA_L2CX]
    b = prm[SA_L2CY]
    m2 = prm[SA_M2]
    # K^-1 g = (al u + be P w, ga P - de Qn u)
    al = ik1 * (prm[SA_M1] * prm[SA_L1CZ] + m2 * prm[SA_SMALL_L])
    be = ik1 * m2
    ga = ik2 * m2 * prm[SA_G + 2]
    de = ik2 * m2
    ua = ca1 * gx + sa1 * gy
    wa = sa1 * gx - ca1 * gy
    Pa = a * ca2 + b * sa2
    Qa = b * ca2 - a * sa2
    dt1 = th1 - a1
    dt2 = th2 - a2
    d1 = dt1
    d2 = dt2
    sd1, o1 = sin_omc(d1)
    sd2, o2 = sin_omc(d2)
    for _ in range(n):
        u = ua - (wa * sd1 + ua * o1)
        w = wa + (ua * sd1 - wa * o1)
        P = Pa + (Qa * sd2 - Pa * o2)
        Qn = Qa - (Pa * sd2 + Qa * o2)
        d1 = (dt1 - al * u) - be * (P * w)
        d2 = (dt2 - ga * P) + de * (Qn * u)
        sd1, o1 = sin_omc(d1)
        sd2, o2 = sin_omc(d2)
    return (a1 + d1, a2 + d2, ca1 - (sa1 * sd1 + ca1 * o1), sa1 + (ca1 * sd1 - sa1 * o1),
            ca2 - (sa2 * sd2 + ca2 * o2), sa2 + (ca2 * sd2 - sa2 * o2))


@njit(cache=True, fastmath=False)
def sim_arm_gravity_jacobian(prm, q1, q2):
    """dg/dq of :func:`sim_arm_gravity` (second derivatives of the c.o.g.)."""
    return sim_arm_gravity_jacobian_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2),
                                       math.sin(q2))


# ---------------------------------------------------------------------------
# Laboratory arm (thesis appendix C).  Every point of interest (the tip and the
# four centres of gravity (C.11)) has the generic form
#   r = [rho c1 C - lam s1 + kap c1,  -rho S,  -rho s1 C - lam c1 - kap s1],
#   C = cos(q2 + phi), S = sin(q2 + phi),
# the tip with rho = sqrt(a^2 + b^2), phi = atan2(-a, b), lam = l, kap = 0
# ((C.1)-(C.3) with a s2 + b c2 = rho cos(q2 + phi)).
# Parameter vector: LAB_ARM_LAYOUT, packed by LaboratoryArm.kernel_params; the
# four point masses are records of LAB_ARM_MASS, one after the other.
# The thesis gives no inertia matrix for this arm: M(q) and C are built from
# the four masses as point masses at their c.o.g. (an assumption).
# ---------------------------------------------------------------------------
LAB_ARM_NMASS = 4
LAB_ARM_MASS = FlatLayout("laboratory arm point mass", (
    ("m", 1, "mass, kg"),
    ("rho", 1, "rho of the generic point, m"),
    ("phi", 1, "phi of the generic point, rad"),
    ("lam", 1, "lam of the generic point, m"),
    ("kap", 1, "kap of the generic point, m"),
))
LAB_ARM_LAYOUT = FlatLayout("laboratory arm", (
    ("l", 1, "offset l, m"),
    ("rho_tip", 1, "rho of the tip, sqrt(a^2 + b^2), m"),
    ("phi_tip", 1, "phi of the tip, atan2(-a, b), rad"),
    ("g", 3, "gravity acceleration vector (gx, gy, gz), base frame, m/s^2"),
    ("masses", LAB_ARM_NMASS * LAB_ARM_MASS.size, "the point masses (LAB_ARM_MASS records)"),
))
LAB_ARM_NPARAM = LAB_ARM_LAYOUT.size
LA_SMALL_L, LA_RHO_TIP, LA_PHI_TIP, LA_G, LA_MASSES = LAB_ARM_LAYOUT.offsets(
    "l", "rho_tip", "phi_tip", "g", "masses")
LM_SIZE = LAB_ARM_MASS.size
LM_M, LM_RHO, LM_PHI, LM_LAM, LM_KAP = LAB_ARM_MASS.offsets("m", "rho", "phi", "lam", "kap")


@njit(cache=True, fastmath=False)
def _generic_point_cs(rho, phi, lam, kap, c1, s1, c2, s2):
    """Position, first and second derivatives of the generic point, from the
    cosines and sines of the joint angles (``rho cos(q2 + phi)`` by angle
    addition; ``phi`` is a constant parameter)."""
    if phi == 0.0:
        rc = rho
        rs = 0.0
    else:
        rc = rho * math.cos(phi)
        rs = rho * math.sin(phi)
    rC = rc * c2 - rs * s2  # rho cos(q2 + phi)
    rS = rc * s2 + rs * c2  # rho sin(q2 + phi)
    r = (rC * c1 - lam * s1 + kap * c1, -rS, -rC * s1 - lam * c1 - kap * s1)
    r_1 = (-rC * s1 - lam * c1 - kap * s1, 0.0, -rC * c1 + lam * s1 - kap * c1)
    r_2 = (-rS * c1, -rC, rS * s1)
    r_11 = (-rC * c1 + lam * s1 - kap * c1, 0.0, rC * s1 + lam * c1 + kap * s1)
    r_12 = (rS * s1, 0.0, rS * c1)
    r_22 = (-rC * c1, rS, rC * s1)
    return r, r_1, r_2, r_11, r_12, r_22


@njit(cache=True, fastmath=False)
def lab_arm_kinematics_cs(prm, c1, s1, c2, s2):
    """:func:`lab_arm_kinematics` from ``cos/sin`` of the joint angles."""
    r, r_1, r_2, _, _, _ = _generic_point_cs(prm[LA_RHO_TIP], prm[LA_PHI_TIP], prm[LA_SMALL_L],
                                             0.0, c1, s1, c2, s2)
    return (r[0], r[1], r[2], r_1[0], r_2[0], r_1[1], r_2[1], r_1[2], r_2[2])


@njit(cache=True, fastmath=False)
def lab_arm_kinematics(prm, q1, q2):
    """FK (C.1)-(C.3) and Jacobian (C.10)."""
    return lab_arm_kinematics_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2))


@njit(cache=True, fastmath=False)
def lab_arm_dynamics_cs(prm, c1, s1, c2, s2, qd1, qd2):
    """:func:`lab_arm_dynamics` from ``cos/sin`` of the joint angles."""
    m11 = 0.0
    m12 = 0.0
    m22 = 0.0
    h1 = 0.0
    h2 = 0.0
    for i in range(LAB_ARM_NMASS):
        o = LA_MASSES + LM_SIZE * i
        m = prm[o + LM_M]
        _, r_1, r_2, r_11, r_12, r_22 = _generic_point_cs(
            prm[o + LM_RHO], prm[o + LM_PHI], prm[o + LM_LAM], prm[o + LM_KAP], c1, s1, c2, s2)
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
def lab_arm_dynamics(prm, q1, q2, qd1, qd2):
    """Point-mass M = sum m J_i^T J_i and h = sum m J_i^T (d2 r_i/dq2 : qd qd)."""
    return lab_arm_dynamics_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2),
                               qd1, qd2)


@njit(cache=True, fastmath=False)
def lab_arm_gravity_cs(prm, c1, s1, c2, s2):
    """:func:`lab_arm_gravity` from ``cos/sin`` of the joint angles."""
    gx = prm[LA_G]
    gy = prm[LA_G + 1]
    gz = prm[LA_G + 2]
    g1 = 0.0
    g2 = 0.0
    for i in range(LAB_ARM_NMASS):
        o = LA_MASSES + LM_SIZE * i
        m = prm[o + LM_M]
        _, r_1, r_2, _, _, _ = _generic_point_cs(prm[o + LM_RHO], prm[o + LM_PHI], prm[o + LM_LAM],
                                                 prm[o + LM_KAP], c1, s1, c2, s2)
        g1 -= m * (r_1[0] * gx + r_1[1] * gy + r_1[2] * gz)
        g2 -= m * (r_2[0] * gx + r_2[1] * gy + r_2[2] * gz)
    return g1, g2


@njit(cache=True, fastmath=False)
def lab_arm_gravity(prm, q1, q2):
    """g(q) = -sum m_i (d r_i/dq)^T g_vec; equals (C.13) for g_vec = (0, 0, +g)."""
    return lab_arm_gravity_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2))


@njit(cache=True, fastmath=False)
def lab_arm_gravity_jacobian_cs(prm, c1, s1, c2, s2):
    """:func:`lab_arm_gravity_jacobian` from ``cos/sin`` of the joint angles."""
    gx = prm[LA_G]
    gy = prm[LA_G + 1]
    gz = prm[LA_G + 2]
    G11 = 0.0
    G12 = 0.0
    G22 = 0.0
    for i in range(LAB_ARM_NMASS):
        o = LA_MASSES + LM_SIZE * i
        m = prm[o + LM_M]
        _, _, _, r_11, r_12, r_22 = _generic_point_cs(
            prm[o + LM_RHO], prm[o + LM_PHI], prm[o + LM_LAM], prm[o + LM_KAP], c1, s1, c2, s2)
        G11 -= m * (r_11[0] * gx + r_11[1] * gy + r_11[2] * gz)
        G12 -= m * (r_12[0] * gx + r_12[1] * gy + r_12[2] * gz)
        G22 -= m * (r_22[0] * gx + r_22[1] * gy + r_22[2] * gz)
    return G11, G12, G12, G22


@njit(cache=True, fastmath=False)
def lab_arm_gravity_jacobian(prm, q1, q2):
    """dg/dq of :func:`lab_arm_gravity`."""
    return lab_arm_gravity_jacobian_cs(prm, math.cos(q1), math.sin(q1), math.cos(q2),
                                       math.sin(q2))


# ---------------------------------------------------------------------------
# Dispatchers: the one compiled arm dispatch, used by the controller, contact
# and simulator kernels and by the tests.  Inlined at numba-IR level
# (``inline="always"``): as ordinary calls LLVM does not inline them (the
# laboratory branch is large), and every call would then pay atomic reference
# counting of the parameter array; inlined, the hot loop stays call-free for
# the simulation arm.  A new arm needs one more branch in each.  Called from
# Python they behave as ordinary compiled functions.
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def kinematics(arm, prm, q1, q2):
    """Dispatch to the arm's forward kinematics and translational Jacobian."""
    if arm == SIM_ARM:
        return sim_arm_kinematics(prm, q1, q2)
    return lab_arm_kinematics(prm, q1, q2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def dynamics(arm, prm, q1, q2, qd1, qd2):
    """Dispatch to the arm's M(q) and C(q, qd) qd."""
    if arm == SIM_ARM:
        return sim_arm_dynamics(prm, q1, q2, qd1, qd2)
    return lab_arm_dynamics(prm, q1, q2, qd1, qd2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def gravity(arm, prm, q1, q2):
    """Dispatch to the arm's gravity torque."""
    if arm == SIM_ARM:
        return sim_arm_gravity(prm, q1, q2)
    return lab_arm_gravity(prm, q1, q2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def gravity_jacobian(arm, prm, q1, q2):
    """Dispatch to the arm's gravity-torque Jacobian dg/dq."""
    if arm == SIM_ARM:
        return sim_arm_gravity_jacobian(prm, q1, q2)
    return lab_arm_gravity_jacobian(prm, q1, q2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def kinematics_cs(arm, prm, c1, s1, c2, s2):
    """:func:`kinematics` from ``cos q1, sin q1, cos q2, sin q2``."""
    if arm == SIM_ARM:
        return sim_arm_kinematics_cs(prm, c1, s1, c2, s2)
    return lab_arm_kinematics_cs(prm, c1, s1, c2, s2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def dynamics_cs(arm, prm, c1, s1, c2, s2, qd1, qd2):
    """:func:`dynamics` from ``cos q1, sin q1, cos q2, sin q2``."""
    if arm == SIM_ARM:
        return sim_arm_dynamics_cs(prm, c1, s1, c2, s2, qd1, qd2)
    return lab_arm_dynamics_cs(prm, c1, s1, c2, s2, qd1, qd2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def gravity_cs(arm, prm, c1, s1, c2, s2):
    """:func:`gravity` from ``cos q1, sin q1, cos q2, sin q2``."""
    if arm == SIM_ARM:
        return sim_arm_gravity_cs(prm, c1, s1, c2, s2)
    return lab_arm_gravity_cs(prm, c1, s1, c2, s2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def gravity_jacobian_cs(arm, prm, c1, s1, c2, s2):
    """:func:`gravity_jacobian` from ``cos q1, sin q1, cos q2, sin q2``."""
    if arm == SIM_ARM:
        return sim_arm_gravity_jacobian_cs(prm, c1, s1, c2, s2)
    return lab_arm_gravity_jacobian_cs(prm, c1, s1, c2, s2)
