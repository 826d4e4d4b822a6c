"""Compiled (numba) controller kernels; the plain versions are in
:mod:`impedance_pbd.control._laws` (tested against them).

Scalar style: 2x2 algebra written out, no allocation.  Parameter layouts:
gains (:data:`~impedance_pbd.control._gains.GAIN_NPARAM`) and controller
(:data:`~impedance_pbd.control._gains.CTRL_NPARAM`) in ``_gains.py``; the
reference vector ``r`` (REF_NPARAM) is
``0-2 x_ref, 3-5 xd_ref, 6-7 theta_ref, 8-9 thetad_ref, 10-11 thetadd_ref``
(12-17 are the hand path, used by the simulator).
"""

from __future__ import annotations

from numba import njit

from impedance_pbd.robots import _kernels as rk

REF_NPARAM = 18


# Arm dispatch inlined at numba-IR level.  The dispatchers of
# ``robots._kernels`` are ordinary calls that LLVM does not inline (the
# laboratory branch is large), and every call then pays atomic reference
# counting of the parameter array; these wrappers keep the hot loop call-free
# for the simulation arm.  A new arm needs one more branch here.
@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def kinematics(arm, prm, q1, q2):
    """Inlined :func:`impedance_pbd.robots._kernels.kinematics`."""
    if arm == rk.SIM_ARM:
        return rk.sim_arm_kinematics(prm, q1, q2)
    return rk.lab_arm_kinematics(prm, q1, q2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def dynamics(arm, prm, q1, q2, qd1, qd2):
    """Inlined :func:`impedance_pbd.robots._kernels.dynamics`."""
    if arm == rk.SIM_ARM:
        return rk.sim_arm_dynamics(prm, q1, q2, qd1, qd2)
    return rk.lab_arm_dynamics(prm, q1, q2, qd1, qd2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def gravity(arm, prm, q1, q2):
    """Inlined :func:`impedance_pbd.robots._kernels.gravity`."""
    if arm == rk.SIM_ARM:
        return rk.sim_arm_gravity(prm, q1, q2)
    return rk.lab_arm_gravity(prm, q1, q2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def gravity_jacobian(arm, prm, q1, q2):
    """Inlined :func:`impedance_pbd.robots._kernels.gravity_jacobian`."""
    if arm == rk.SIM_ARM:
        return rk.sim_arm_gravity_jacobian(prm, q1, q2)
    return rk.lab_arm_gravity_jacobian(prm, q1, q2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def static_link_position(arm, prm, k1, k2, th1, th2, n, solver):
    """``q_bar(theta)``: ``n`` fixed-point steps (5.10)-(5.11) from ``q_hat_0 = theta``
    (``solver == 0``), or ``n`` Newton steps on ``q + K^-1 g(q) = theta`` (``solver == 1``)."""
    c1 = 1.0 / k1
    c2 = 1.0 / k2
    q1 = th1
    q2 = th2
    if solver == 0.0:
        for _ in range(n):
            g1, g2 = gravity(arm, prm, q1, q2)
            q1 = th1 - c1 * g1
            q2 = th2 - c2 * g2
    else:
        for _ in range(n):
            g1, g2 = gravity(arm, prm, q1, q2)
            G11, G12, G21, G22 = gravity_jacobian(arm, prm, q1, q2)
            f1 = q1 + c1 * g1 - th1
            f2 = q2 + c2 * g2 - th2
            a11 = 1.0 + c1 * G11
            a12 = c1 * G12
            a21 = c2 * G21
            a22 = 1.0 + c2 * G22
            idet = 1.0 / (a11 * a22 - a12 * a21)
            q1 -= (a22 * f1 - a12 * f2) * idet
            q2 -= (a11 * f2 - a21 * f1) * idet
    return q1, q2


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def controller_torque(arm, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2, thd1, thd2,
                      tau1, tau2):
    """Motor torque ``tau_m`` of (4.9) with ``u`` of (4.10), (4.24) or (4.30)."""
    law = ctrl[0]
    gmode = ctrl[1]
    nit = int(ctrl[2])
    emode = ctrl[3]
    cart = law == 1.0 or law == 2.0
    # Position and Jacobian of the Cartesian error, and the gravity
    # compensation.  The evaluations at the same point sit in one block so
    # that the compiler shares their sines and cosines.
    x0 = x1 = x2 = 0.0
    J00 = J01 = J10 = J11 = J20 = J21 = 0.0
    if cart and emode != 0.0:
        qb1, qb2 = static_link_position(arm, prm, k1, k2, th1, th2, nit, ctrl[12])
        gq1, gq2 = gravity(arm, prm, qb1, qb2)
        x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics(arm, prm, qb1, qb2)
        if emode == 1.0:
            # exact gradient of Lambda(q_bar(theta)): J (I + K^-1 G)^-1
            G11, G12, G21, G22 = gravity_jacobian(arm, prm, qb1, qb2)
            c1 = 1.0 / k1
            c2 = 1.0 / k2
            a11 = 1.0 + c1 * G11
            a12 = c1 * G12
            a21 = c2 * G21
            a22 = 1.0 + c2 * G22
            idet = 1.0 / (a11 * a22 - a12 * a21)
            i11 = a22 * idet
            i12 = -a12 * idet
            i21 = -a21 * idet
            i22 = a11 * idet
            J00, J01 = J00 * i11 + J01 * i21, J00 * i12 + J01 * i22
            J10, J11 = J10 * i11 + J11 * i21, J10 * i12 + J11 * i22
            J20, J21 = J20 * i11 + J21 * i21, J20 * i12 + J21 * i22
        if gmode == 2.0:
            gc1 = gq1
            gc2 = gq2
        elif gmode == 1.0:
            gc1, gc2 = gravity(arm, prm, th1, th2)
        else:
            gc1 = 0.0
            gc2 = 0.0
    else:
        if cart:
            x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics(arm, prm, th1, th2)
        if gmode == 2.0:
            qb1, qb2 = static_link_position(arm, prm, k1, k2, th1, th2, nit, ctrl[12])
            gc1, gc2 = gravity(arm, prm, qb1, qb2)
        elif gmode == 1.0:
            gc1, gc2 = gravity(arm, prm, th1, th2)
        else:
            gc1 = 0.0
            gc2 = 0.0
    bt1 = gn[26]
    bt2 = gn[27]
    u1 = gc1
    u2 = gc2
    if law != 3.0:
        u1 += bt1 * r[10]
        u2 += bt2 * r[11]
    if law == 0.0:  # joint impedance (4.10)
        e1 = th1 - r[6]
        e2 = th2 - r[7]
        ed1 = thd1 - r[8]
        ed2 = thd2 - r[9]
        u1 -= gn[18] * e1 + gn[19] * e2 + gn[22] * ed1 + gn[23] * ed2
        u2 -= gn[20] * e1 + gn[21] * e2 + gn[24] * ed1 + gn[25] * ed2
    elif cart:
        if law == 1.0:  # Cartesian impedance (4.24)
            e0 = x0 - r[0]
            e1 = x1 - r[1]
            e2 = x2 - r[2]
            v0 = J00 * thd1 + J01 * thd2 - r[3]
            v1 = J10 * thd1 + J11 * thd2 - r[4]
            v2 = J20 * thd1 + J21 * thd2 - r[5]
            F0 = gn[0] * e0 + gn[1] * e1 + gn[2] * e2 + gn[9] * v0 + gn[10] * v1 + gn[11] * v2
            F1 = gn[3] * e0 + gn[4] * e1 + gn[5] * e2 + gn[12] * v0 + gn[13] * v1 + gn[14] * v2
            F2 = gn[6] * e0 + gn[7] * e1 + gn[8] * e2 + gn[15] * v0 + gn[16] * v1 + gn[17] * v2
            u1 -= J00 * F0 + J10 * F1 + J20 * F2
            u2 -= J01 * F0 + J11 * F1 + J21 * F2
        else:  # joint-space approximation (4.30): -J^T K_x J (theta - theta_ref) - D_th ...
            e1 = th1 - r[6]
            e2 = th2 - r[7]
            ed1 = thd1 - r[8]
            ed2 = thd2 - r[9]
            d0 = J00 * e1 + J01 * e2
            d1 = J10 * e1 + J11 * e2
            d2 = J20 * e1 + J21 * e2
            F0 = gn[0] * d0 + gn[1] * d1 + gn[2] * d2
            F1 = gn[3] * d0 + gn[4] * d1 + gn[5] * d2
            F2 = gn[6] * d0 + gn[7] * d1 + gn[8] * d2
            u1 -= J00 * F0 + J10 * F1 + J20 * F2 + gn[22] * ed1 + gn[23] * ed2
            u2 -= J01 * F0 + J11 * F1 + J21 * F2 + gn[24] * ed1 + gn[25] * ed2
    # torque-feedback inner law (4.9)
    r1 = b1 / bt1
    r2 = b2 / bt2
    return r1 * u1 + (1.0 - r1) * tau1, r2 * u2 + (1.0 - r2) * tau2
