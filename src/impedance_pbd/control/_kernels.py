"""Compiled (numba) controller kernels; the plain versions are in
:mod:`impedance_pbd.control._laws` (tested against them).

Scalar style: 2x2 algebra written out, no allocation.  Parameter layouts:
the gain set ``gn`` (``GAIN``), the settings ``ctrl`` (``CTRL``) and the
references ``r`` (``REF``; its hand path is the simulator's) are the tables of
:mod:`impedance_pbd.control._layouts`, read here by field through their offset
constants (``gn[G_KX + 3 * i + j]`` is ``K_x[i, j]``).
"""

from __future__ import annotations

import math

from numba import njit

from impedance_pbd.control._layouts import (
    C_ERROR_AT,
    C_GRAVITY,
    C_ITERATIONS,
    C_LAW,
    C_SOLVER,
    G_BTH,
    G_DTH,
    G_DX,
    G_KTH,
    G_KX,
    R_TH,
    R_THD,
    R_THDD,
    R_X,
    R_XD,
    REF_NPARAM,
)
from impedance_pbd.robots import _kernels as rk
from impedance_pbd.robots._kernels import gravity_cs, gravity_jacobian_cs, kinematics_cs

__all__ = ["REF_NPARAM", "static_link_position", "static_link_position_cs", "controller_torque",
           "controller_torque_cs", "controller_geometry", "controller_law"]


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def static_link_position_cs(arm, prm, k1, k2, th1, th2, ct1, st1, ct2, st2, a1, a2, ca1, sa1,
                            ca2, sa2, n, solver):
    """:func:`static_link_position` with the sines and cosines.

    ``ct1, st1, ct2, st2`` are ``cos/sin`` of ``theta``; ``a1, a2`` an angle
    pair near ``theta`` (within a few hundredths of a radian, e.g. ``theta``
    itself) with ``cos/sin`` ``ca1, sa1, ca2, sa2``, from which those of the
    iterates are obtained by :func:`~impedance_pbd.robots._kernels.sincos_near`
    (the iterates differ from ``theta`` by ``K^-1 g``, milliradians).

    Returns
    -------
    q1, q2 : float
        ``q_bar``, rad.
    c1, s1, c2, s2 : float
        ``cos/sin`` of ``q_bar``.
    """
    ic1 = 1.0 / k1
    ic2 = 1.0 / k2
    if solver == 0.0 and arm == rk.SIM_ARM:
        return rk.sim_arm_fixed_point_cs(prm, ic1, ic2, th1, th2, a1, a2, ca1, sa1, ca2, sa2,
                                         n)
    return _static_link_position_loop_cs(arm, prm, ic1, ic2, th1, th2, ct1, st1, ct2, st2, a1,
                                         a2, ca1, sa1, ca2, sa2, n, solver)


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def _static_link_position_loop_cs(arm, prm, ic1, ic2, th1, th2, ct1, st1, ct2, st2, a1, a2,
                                  ca1, sa1, ca2, sa2, n, solver):
    """The iterations of :func:`static_link_position_cs` other than the simulation
    arm's fixed point: a kernel of its own, not inlined (compile time), with the
    simulator's flags; its results end in additions or come from ``sincos_near``
    (a call either way), so no multiply-add fuses across the call."""
    q1 = th1
    q2 = th2
    c1 = ct1
    s1 = st1
    c2 = ct2
    s2 = st2
    if solver == 0.0:
        for _ in range(n):
            g1, g2 = gravity_cs(arm, prm, c1, s1, c2, s2)
            q1 = th1 - ic1 * g1
            q2 = th2 - ic2 * g2
            c1, s1 = rk.sincos_near(q1, a1, ca1, sa1)
            c2, s2 = rk.sincos_near(q2, a2, ca2, sa2)
    else:
        for _ in range(n):
            g1, g2 = gravity_cs(arm, prm, c1, s1, c2, s2)
            G11, G12, G21, G22 = gravity_jacobian_cs(arm, prm, c1, s1, c2, s2)
            f1 = q1 + ic1 * g1 - th1
            f2 = q2 + ic2 * g2 - th2
            a11 = 1.0 + ic1 * G11
            a12 = ic1 * G12
            a21 = ic2 * G21
            a22 = 1.0 + ic2 * G22
            idet = 1.0 / (a11 * a22 - a12 * a21)
            q1 -= (a22 * f1 - a12 * f2) * idet
            q2 -= (a11 * f2 - a21 * f1) * idet
            c1, s1 = rk.sincos_near(q1, a1, ca1, sa1)
            c2, s2 = rk.sincos_near(q2, a2, ca2, sa2)
    return q1, q2, c1, s1, c2, s2


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def static_link_position(arm, prm, k1, k2, th1, th2, n, solver):
    """``q_bar(theta)``: ``n`` fixed-point steps (5.10)-(5.11) from ``q_hat_0 = theta``
    (``solver == 0``), or ``n`` Newton steps on ``q + K^-1 g(q) = theta`` (``solver == 1``)."""
    ct1 = math.cos(th1)
    st1 = math.sin(th1)
    ct2 = math.cos(th2)
    st2 = math.sin(th2)
    r = static_link_position_cs(arm, prm, k1, k2, th1, th2, ct1, st1, ct2, st2, th1, th2,
                                ct1, st1, ct2, st2, n, solver)
    return r[0], r[1]


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def controller_torque(arm, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2, thd1, thd2,
                      tau1, tau2):
    """Motor torque ``tau_m`` of (4.9) with ``u`` of (4.10), (4.24) or (4.30)."""
    ct1 = math.cos(th1)
    st1 = math.sin(th1)
    ct2 = math.cos(th2)
    st2 = math.sin(th2)
    return controller_torque_cs(arm, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2, thd1, thd2,
                                tau1, tau2, ct1, st1, ct2, st2, th1, th2, ct1, st1, ct2, st2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def controller_torque_cs(arm, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2, thd1, thd2,
                         tau1, tau2, ct1, st1, ct2, st2, a1, a2, ca1, sa1, ca2, sa2):
    """:func:`controller_torque` with ``cos/sin`` of ``theta`` (``ct1 ... st2``) and of
    a nearby angle pair ``a1, a2`` (``ca1 ... sa2``) for the fixed-point iterates,
    see :func:`static_link_position_cs`: :func:`controller_law` of
    :func:`controller_geometry`."""
    geo = controller_geometry(arm, prm, k1, k2, ctrl, th1, th2, ct1, st1, ct2, st2, a1, a2,
                              ca1, sa1, ca2, sa2)
    return controller_law(b1, b2, ctrl, gn, r, th1, th2, thd1, thd2, tau1, tau2, geo)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def controller_geometry(arm, prm, k1, k2, ctrl, th1, th2, ct1, st1, ct2, st2, a1, a2, ca1, sa1,
                        ca2, sa2):
    """The part of the controller that depends on the motor positions only.

    Arguments as :func:`controller_torque_cs`.  The gravity compensation, the
    Cartesian error and its Jacobian at one configuration share its sines and
    cosines; on the simulation arm the fixed-point iteration runs in the rotated
    form of :func:`~impedance_pbd.robots._kernels.sim_arm_fixed_point_cs`.

    Returns
    -------
    geo : tuple (11)
        ``x`` (3, m) and Jacobian ``J`` (row-major 3 x 2, m/rad) of the
        Cartesian error (``Lambda(q_bar)`` and ``J_bar``, or at ``theta``, per
        ``error_at``; zeros for the joint law) and the gravity compensation
        ``g_c`` (2, N m).
    """
    law = ctrl[C_LAW]
    gmode = ctrl[C_GRAVITY]
    nit = int(ctrl[C_ITERATIONS])
    emode = ctrl[C_ERROR_AT]
    cart = law == 1.0 or law == 2.0
    at_bar = cart and emode != 0.0  # Cartesian error at q_bar(theta)
    # one evaluation site per kernel (compile time): select the configuration
    if at_bar or gmode == 2.0:
        _, _, cb1, sb1, cb2, sb2 = static_link_position_cs(
            arm, prm, k1, k2, th1, th2, ct1, st1, ct2, st2, a1, a2, ca1, sa1, ca2, sa2, nit,
            ctrl[C_SOLVER])
    else:
        cb1 = ct1
        sb1 = st1
        cb2 = ct2
        sb2 = st2
    x0 = x1 = x2 = 0.0
    J00 = J01 = J10 = J11 = J20 = J21 = 0.0
    if cart:
        if at_bar:
            kc1, ks1, kc2, ks2 = cb1, sb1, cb2, sb2
        else:
            kc1, ks1, kc2, ks2 = ct1, st1, ct2, st2
        x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics_cs(arm, prm, kc1, ks1, kc2, ks2)
        if emode == 1.0:
            # exact gradient of Lambda(q_bar(theta)): J (I + K^-1 G)^-1
            G11, G12, G21, G22 = gravity_jacobian_cs(arm, prm, cb1, sb1, cb2, sb2)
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
    gc1 = 0.0
    gc2 = 0.0
    if gmode != 0.0:
        if gmode == 2.0:
            gc_1, gs_1, gc_2, gs_2 = cb1, sb1, cb2, sb2
        else:
            gc_1, gs_1, gc_2, gs_2 = ct1, st1, ct2, st2
        gc1, gc2 = gravity_cs(arm, prm, gc_1, gs_1, gc_2, gs_2)
    return x0, x1, x2, J00, J01, J10, J11, J20, J21, gc1, gc2


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def controller_law(b1, b2, ctrl, gn, r, th1, th2, thd1, thd2, tau1, tau2, geo):
    """Motor torque (4.9) from :func:`controller_geometry`'s ``geo`` and the
    velocities, references, gains and joint torques."""
    law = ctrl[C_LAW]
    cart = law == 1.0 or law == 2.0
    x0, x1, x2, J00, J01, J10, J11, J20, J21, gc1, gc2 = geo
    bt1 = gn[G_BTH]
    bt2 = gn[G_BTH + 1]
    u1 = gc1
    u2 = gc2
    if law != 3.0:
        u1 += bt1 * r[R_THDD]
        u2 += bt2 * r[R_THDD + 1]
    if law == 0.0:  # joint impedance (4.10)
        e1 = th1 - r[R_TH]
        e2 = th2 - r[R_TH + 1]
        ed1 = thd1 - r[R_THD]
        ed2 = thd2 - r[R_THD + 1]
        u1 -= gn[G_KTH] * e1 + gn[G_KTH + 1] * e2 + gn[G_DTH] * ed1 + gn[G_DTH + 1] * ed2
        u2 -= (gn[G_KTH + 2] * e1 + gn[G_KTH + 3] * e2
               + gn[G_DTH + 2] * ed1 + gn[G_DTH + 3] * ed2)
    elif cart:
        if law == 1.0:  # Cartesian impedance (4.24)
            e0 = x0 - r[R_X]
            e1 = x1 - r[R_X + 1]
            e2 = x2 - r[R_X + 2]
            v0 = J00 * thd1 + J01 * thd2 - r[R_XD]
            v1 = J10 * thd1 + J11 * thd2 - r[R_XD + 1]
            v2 = J20 * thd1 + J21 * thd2 - r[R_XD + 2]
            F0 = (gn[G_KX] * e0 + gn[G_KX + 1] * e1 + gn[G_KX + 2] * e2
                  + gn[G_DX] * v0 + gn[G_DX + 1] * v1 + gn[G_DX + 2] * v2)
            F1 = (gn[G_KX + 3] * e0 + gn[G_KX + 4] * e1 + gn[G_KX + 5] * e2
                  + gn[G_DX + 3] * v0 + gn[G_DX + 4] * v1 + gn[G_DX + 5] * v2)
            F2 = (gn[G_KX + 6] * e0 + gn[G_KX + 7] * e1 + gn[G_KX + 8] * e2
                  + gn[G_DX + 6] * v0 + gn[G_DX + 7] * v1 + gn[G_DX + 8] * v2)
            u1 -= J00 * F0 + J10 * F1 + J20 * F2
            u2 -= J01 * F0 + J11 * F1 + J21 * F2
        else:  # joint-space approximation (4.30): -J^T K_x J (theta - theta_ref) - D_th ...
            e1 = th1 - r[R_TH]
            e2 = th2 - r[R_TH + 1]
            ed1 = thd1 - r[R_THD]
            ed2 = thd2 - r[R_THD + 1]
            d0 = J00 * e1 + J01 * e2
            d1 = J10 * e1 + J11 * e2
            d2 = J20 * e1 + J21 * e2
            F0 = gn[G_KX] * d0 + gn[G_KX + 1] * d1 + gn[G_KX + 2] * d2
            F1 = gn[G_KX + 3] * d0 + gn[G_KX + 4] * d1 + gn[G_KX + 5] * d2
            F2 = gn[G_KX + 6] * d0 + gn[G_KX + 7] * d1 + gn[G_KX + 8] * d2
            u1 -= J00 * F0 + J10 * F1 + J20 * F2 + gn[G_DTH] * ed1 + gn[G_DTH + 1] * ed2
            u2 -= J01 * F0 + J11 * F1 + J21 * F2 + gn[G_DTH + 2] * ed1 + gn[G_DTH + 3] * ed2
    # torque-feedback inner law (4.9)
    r1 = b1 / bt1
    r2 = b2 / bt2
    return r1 * u1 + (1.0 - r1) * tau1, r2 * u2 + (1.0 - r2) * tau2
