"""The compiled closed-loop simulator: plant (4.1)-(4.5), environment,
controller and the fixed-step Dormand-Prince integrator in one numba loop.

State ``y`` (NSTATE = 10): ``q1 q2 qd1 qd2 theta1 theta2 thetad1 thetad2 s sd``,
the last two the gain filter (5.1) driven by the hysteresis switch ``Q``.

The plain-Python twin of this module is :mod:`impedance_pbd.simulation._twin`
(tested against it): an independent implementation from the robots' numpy
models and the numpy control laws, so it is kept hand-written rather than
being this kernel's ``py_func``.

Performance notes: the whole time loop is one compiled function; the helpers
are inlined at numba-IR level (``inline="always"``) and take the parameter
vectors, references and gains as tuples of floats and the state as a tuple,
because every array passed to a helper costs two atomic reference-count
updates per call.  Scalar-style 2x2 algebra, no allocation inside the loop.
Per step: six closed-loop evaluations, each with the controller's fixed-point
iteration (five sequential gravity evaluations).  Sines and cosines: libm is
called four times per step, for the link and motor angles at the start of the
step (``_base``); every other angle of the step (the stage angles, the
fixed-point iterates, ``q_bar``) lies within milliradians of those, and its
sine and cosine follow by angle addition with a Taylor series of the small
difference (``robots._kernels.sincos_near``, exact to round-off; libm again
beyond 0.05 rad).  On the simulation arm the fixed-point iteration carries
the gravity terms themselves, which rotate with the angles
(``robots._kernels.sim_arm_fixed_point_cs``): a shorter chain of dependent
operations, which is what bounds the iteration's speed.  FMA contraction
(``fastmath={"contract"}``, no reassociation) shortens it further.  The
results equal those of evaluating every kernel with libm to round-off (the
differences are of the size that a one-ulp change of the initial state
makes).  About 0.85 us per step for the Cartesian law on one core (1.8 us
with libm everywhere).  Note that numba's cache does not see changes in
other modules' kernels (``robots/_kernels.py``, ``control/_kernels.py``):
delete the ``*.nbi``/``*.nbc`` files under ``__pycache__`` after editing them.

Output columns (NOUT = 28) of :func:`simulate_kernel`, one row per sample:
0 t, 1-2 q, 3-4 qd, 5-6 theta, 7-8 thetad, 9-10 tau (joint torque),
11-12 tau_m (motor torque after saturation), 13-15 x (end-effector),
16-18 xd, 19-21 f (force on the environment, = -contact part of f_ext),
22 f_n (normal force magnitude), 23-25 f_hand (hand force on the robot),
26 Q (hysteresis switch), 27 s (filtered switch).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from impedance_pbd.contact._kernels import contact_force
from impedance_pbd.control._kernels import controller_torque_cs
from impedance_pbd.robots._kernels import dynamics_cs, gravity_cs, kinematics_cs, sincos_near

NSTATE = 10
NOUT = 28

# Dormand-Prince 5(4) tableau; the 5th-order weights are used at a fixed step
# (Simulink ode5).  B7 = 0, so six stages per step.
C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = (9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0,
                           -5103.0 / 18656.0)
B1, B3, B4, B5, B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _lerp(refs, k, k1, c, j):
    return refs[k, j] + c * (refs[k1, j] - refs[k, j])


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _interp(refs, k, c, joint, hand):
    """Row ``k`` of ``refs`` linearly interpolated toward row ``k + 1`` at fraction
    ``c``, as a tuple (REF_NPARAM).  The joint references (6-9) only if ``joint``
    (joint and joint-approximation laws), the hand path (12-17) only if ``hand``;
    zeros otherwise (unused then)."""
    k1 = k + 1 if (c != 0.0 and k + 1 < refs.shape[0]) else k
    r6 = r7 = r8 = r9 = 0.0
    if joint:
        r6 = _lerp(refs, k, k1, c, 6)
        r7 = _lerp(refs, k, k1, c, 7)
        r8 = _lerp(refs, k, k1, c, 8)
        r9 = _lerp(refs, k, k1, c, 9)
    r12 = r13 = r14 = r15 = r16 = r17 = 0.0
    if hand:
        r12 = _lerp(refs, k, k1, c, 12)
        r13 = _lerp(refs, k, k1, c, 13)
        r14 = _lerp(refs, k, k1, c, 14)
        r15 = _lerp(refs, k, k1, c, 15)
        r16 = _lerp(refs, k, k1, c, 16)
        r17 = _lerp(refs, k, k1, c, 17)
    return (_lerp(refs, k, k1, c, 0), _lerp(refs, k, k1, c, 1), _lerp(refs, k, k1, c, 2),
            _lerp(refs, k, k1, c, 3), _lerp(refs, k, k1, c, 4), _lerp(refs, k, k1, c, 5),
            r6, r7, r8, r9, _lerp(refs, k, k1, c, 10), _lerp(refs, k, k1, c, 11),
            r12, r13, r14, r15, r16, r17)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _gains(gains, k, c, s):
    """Gain set at sample ``k`` + ``c``: ``G_free + (G_con - G_free) s`` (5.1 blend),
    as a tuple (GAIN_NPARAM); ``gains`` has 1 (constant) or n rows."""
    if gains.shape[0] == 1:
        h0 = gains[0, 0, 0] + (gains[0, 1, 0] - gains[0, 0, 0]) * s
        h1 = gains[0, 0, 1] + (gains[0, 1, 1] - gains[0, 0, 1]) * s
        h2 = gains[0, 0, 2] + (gains[0, 1, 2] - gains[0, 0, 2]) * s
        h3 = gains[0, 0, 3] + (gains[0, 1, 3] - gains[0, 0, 3]) * s
        h4 = gains[0, 0, 4] + (gains[0, 1, 4] - gains[0, 0, 4]) * s
        h5 = gains[0, 0, 5] + (gains[0, 1, 5] - gains[0, 0, 5]) * s
        h6 = gains[0, 0, 6] + (gains[0, 1, 6] - gains[0, 0, 6]) * s
        h7 = gains[0, 0, 7] + (gains[0, 1, 7] - gains[0, 0, 7]) * s
        h8 = gains[0, 0, 8] + (gains[0, 1, 8] - gains[0, 0, 8]) * s
        h9 = gains[0, 0, 9] + (gains[0, 1, 9] - gains[0, 0, 9]) * s
        h10 = gains[0, 0, 10] + (gains[0, 1, 10] - gains[0, 0, 10]) * s
        h11 = gains[0, 0, 11] + (gains[0, 1, 11] - gains[0, 0, 11]) * s
        h12 = gains[0, 0, 12] + (gains[0, 1, 12] - gains[0, 0, 12]) * s
        h13 = gains[0, 0, 13] + (gains[0, 1, 13] - gains[0, 0, 13]) * s
        h14 = gains[0, 0, 14] + (gains[0, 1, 14] - gains[0, 0, 14]) * s
        h15 = gains[0, 0, 15] + (gains[0, 1, 15] - gains[0, 0, 15]) * s
        h16 = gains[0, 0, 16] + (gains[0, 1, 16] - gains[0, 0, 16]) * s
        h17 = gains[0, 0, 17] + (gains[0, 1, 17] - gains[0, 0, 17]) * s
        h18 = gains[0, 0, 18] + (gains[0, 1, 18] - gains[0, 0, 18]) * s
        h19 = gains[0, 0, 19] + (gains[0, 1, 19] - gains[0, 0, 19]) * s
        h20 = gains[0, 0, 20] + (gains[0, 1, 20] - gains[0, 0, 20]) * s
        h21 = gains[0, 0, 21] + (gains[0, 1, 21] - gains[0, 0, 21]) * s
        h22 = gains[0, 0, 22] + (gains[0, 1, 22] - gains[0, 0, 22]) * s
        h23 = gains[0, 0, 23] + (gains[0, 1, 23] - gains[0, 0, 23]) * s
        h24 = gains[0, 0, 24] + (gains[0, 1, 24] - gains[0, 0, 24]) * s
        h25 = gains[0, 0, 25] + (gains[0, 1, 25] - gains[0, 0, 25]) * s
        h26 = gains[0, 0, 26] + (gains[0, 1, 26] - gains[0, 0, 26]) * s
        h27 = gains[0, 0, 27] + (gains[0, 1, 27] - gains[0, 0, 27]) * s
        return (h0, h1, h2, h3, h4, h5, h6, h7, h8, h9, h10, h11, h12, h13, h14, h15, h16,
                h17, h18, h19, h20, h21, h22, h23, h24, h25, h26, h27)
    k1 = k + 1 if k + 1 < gains.shape[0] else k
    g0 = gains[k, 0, 0] + c * (gains[k1, 0, 0] - gains[k, 0, 0])
    g0 = g0 + (gains[k, 1, 0] + c * (gains[k1, 1, 0] - gains[k, 1, 0]) - g0) * s
    g1 = gains[k, 0, 1] + c * (gains[k1, 0, 1] - gains[k, 0, 1])
    g1 = g1 + (gains[k, 1, 1] + c * (gains[k1, 1, 1] - gains[k, 1, 1]) - g1) * s
    g2 = gains[k, 0, 2] + c * (gains[k1, 0, 2] - gains[k, 0, 2])
    g2 = g2 + (gains[k, 1, 2] + c * (gains[k1, 1, 2] - gains[k, 1, 2]) - g2) * s
    g3 = gains[k, 0, 3] + c * (gains[k1, 0, 3] - gains[k, 0, 3])
    g3 = g3 + (gains[k, 1, 3] + c * (gains[k1, 1, 3] - gains[k, 1, 3]) - g3) * s
    g4 = gains[k, 0, 4] + c * (gains[k1, 0, 4] - gains[k, 0, 4])
    g4 = g4 + (gains[k, 1, 4] + c * (gains[k1, 1, 4] - gains[k, 1, 4]) - g4) * s
    g5 = gains[k, 0, 5] + c * (gains[k1, 0, 5] - gains[k, 0, 5])
    g5 = g5 + (gains[k, 1, 5] + c * (gains[k1, 1, 5] - gains[k, 1, 5]) - g5) * s
    g6 = gains[k, 0, 6] + c * (gains[k1, 0, 6] - gains[k, 0, 6])
    g6 = g6 + (gains[k, 1, 6] + c * (gains[k1, 1, 6] - gains[k, 1, 6]) - g6) * s
    g7 = gains[k, 0, 7] + c * (gains[k1, 0, 7] - gains[k, 0, 7])
    g7 = g7 + (gains[k, 1, 7] + c * (gains[k1, 1, 7] - gains[k, 1, 7]) - g7) * s
    g8 = gains[k, 0, 8] + c * (gains[k1, 0, 8] - gains[k, 0, 8])
    g8 = g8 + (gains[k, 1, 8] + c * (gains[k1, 1, 8] - gains[k, 1, 8]) - g8) * s
    g9 = gains[k, 0, 9] + c * (gains[k1, 0, 9] - gains[k, 0, 9])
    g9 = g9 + (gains[k, 1, 9] + c * (gains[k1, 1, 9] - gains[k, 1, 9]) - g9) * s
    g10 = gains[k, 0, 10] + c * (gains[k1, 0, 10] - gains[k, 0, 10])
    g10 = g10 + (gains[k, 1, 10] + c * (gains[k1, 1, 10] - gains[k, 1, 10]) - g10) * s
    g11 = gains[k, 0, 11] + c * (gains[k1, 0, 11] - gains[k, 0, 11])
    g11 = g11 + (gains[k, 1, 11] + c * (gains[k1, 1, 11] - gains[k, 1, 11]) - g11) * s
    g12 = gains[k, 0, 12] + c * (gains[k1, 0, 12] - gains[k, 0, 12])
    g12 = g12 + (gains[k, 1, 12] + c * (gains[k1, 1, 12] - gains[k, 1, 12]) - g12) * s
    g13 = gains[k, 0, 13] + c * (gains[k1, 0, 13] - gains[k, 0, 13])
    g13 = g13 + (gains[k, 1, 13] + c * (gains[k1, 1, 13] - gains[k, 1, 13]) - g13) * s
    g14 = gains[k, 0, 14] + c * (gains[k1, 0, 14] - gains[k, 0, 14])
    g14 = g14 + (gains[k, 1, 14] + c * (gains[k1, 1, 14] - gains[k, 1, 14]) - g14) * s
    g15 = gains[k, 0, 15] + c * (gains[k1, 0, 15] - gains[k, 0, 15])
    g15 = g15 + (gains[k, 1, 15] + c * (gains[k1, 1, 15] - gains[k, 1, 15]) - g15) * s
    g16 = gains[k, 0, 16] + c * (gains[k1, 0, 16] - gains[k, 0, 16])
    g16 = g16 + (gains[k, 1, 16] + c * (gains[k1, 1, 16] - gains[k, 1, 16]) - g16) * s
    g17 = gains[k, 0, 17] + c * (gains[k1, 0, 17] - gains[k, 0, 17])
    g17 = g17 + (gains[k, 1, 17] + c * (gains[k1, 1, 17] - gains[k, 1, 17]) - g17) * s
    g18 = gains[k, 0, 18] + c * (gains[k1, 0, 18] - gains[k, 0, 18])
    g18 = g18 + (gains[k, 1, 18] + c * (gains[k1, 1, 18] - gains[k, 1, 18]) - g18) * s
    g19 = gains[k, 0, 19] + c * (gains[k1, 0, 19] - gains[k, 0, 19])
    g19 = g19 + (gains[k, 1, 19] + c * (gains[k1, 1, 19] - gains[k, 1, 19]) - g19) * s
    g20 = gains[k, 0, 20] + c * (gains[k1, 0, 20] - gains[k, 0, 20])
    g20 = g20 + (gains[k, 1, 20] + c * (gains[k1, 1, 20] - gains[k, 1, 20]) - g20) * s
    g21 = gains[k, 0, 21] + c * (gains[k1, 0, 21] - gains[k, 0, 21])
    g21 = g21 + (gains[k, 1, 21] + c * (gains[k1, 1, 21] - gains[k, 1, 21]) - g21) * s
    g22 = gains[k, 0, 22] + c * (gains[k1, 0, 22] - gains[k, 0, 22])
    g22 = g22 + (gains[k, 1, 22] + c * (gains[k1, 1, 22] - gains[k, 1, 22]) - g22) * s
    g23 = gains[k, 0, 23] + c * (gains[k1, 0, 23] - gains[k, 0, 23])
    g23 = g23 + (gains[k, 1, 23] + c * (gains[k1, 1, 23] - gains[k, 1, 23]) - g23) * s
    g24 = gains[k, 0, 24] + c * (gains[k1, 0, 24] - gains[k, 0, 24])
    g24 = g24 + (gains[k, 1, 24] + c * (gains[k1, 1, 24] - gains[k, 1, 24]) - g24) * s
    g25 = gains[k, 0, 25] + c * (gains[k1, 0, 25] - gains[k, 0, 25])
    g25 = g25 + (gains[k, 1, 25] + c * (gains[k1, 1, 25] - gains[k, 1, 25]) - g25) * s
    g26 = gains[k, 0, 26] + c * (gains[k1, 0, 26] - gains[k, 0, 26])
    g26 = g26 + (gains[k, 1, 26] + c * (gains[k1, 1, 26] - gains[k, 1, 26]) - g26) * s
    g27 = gains[k, 0, 27] + c * (gains[k1, 0, 27] - gains[k, 0, 27])
    g27 = g27 + (gains[k, 1, 27] + c * (gains[k1, 1, 27] - gains[k, 1, 27]) - g27) * s
    return (g0, g1, g2, g3, g4, g5, g6, g7, g8, g9, g10, g11, g12, g13, g14, g15, g16, g17,
            g18, g19, g20, g21, g22, g23, g24, g25, g26, g27)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _friction(plant, i, w):
    """Motor friction of joint ``i`` (0/1) at speed ``w`` (see MotorFriction)."""
    fv = plant[6 + i]
    fc = plant[8 + i]
    fs = plant[10 + i]
    if fc == 0.0 and fs == 0.0:
        return fv * w
    vs = plant[12 + i]
    level = fc + (fs - fc) * math.exp(-(w / vs) * (w / vs))
    return fv * w + level * math.tanh(w / plant[14 + i])


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _rhs(arm, prm, plant, env, ctrl, gn, r, y, Q, held, tmh1, tmh2, base):
    """Closed-loop derivative of the state tuple ``y`` and the observed signals.

    ``base`` = ``(q1, q2, theta1, theta2)`` at the start of the step and their
    cosines and sines ``(cos q1, sin q1, cos q2, sin q2, cos theta1, ...)``: the
    stage angles and the fixed-point iterates lie within milliradians of them,
    and their sines and cosines follow by angle addition (``sincos_near``).

    Returns
    -------
    dy : tuple (NSTATE)
    obs : tuple (17): tau (2), tau_m (2), x (3), xd (3), force on the environment (3),
        normal force, hand force (3)
    """
    q1 = y[0]
    q2 = y[1]
    qd1 = y[2]
    qd2 = y[3]
    th1 = y[4]
    th2 = y[5]
    thd1 = y[6]
    thd2 = y[7]
    k1 = plant[0]
    k2 = plant[1]
    b1 = plant[2]
    b2 = plant[3]
    # joint torque (4.3)/(4.5)
    tau1 = k1 * (th1 - q1) + plant[4] * (thd1 - qd1)
    tau2 = k2 * (th2 - q2) + plant[5] * (thd2 - qd2)
    # end-effector, contact and hand forces on the robot, mapped by J^T (4.4)
    cq1, sq1 = sincos_near(q1, base[0], base[4], base[5])
    cq2, sq2 = sincos_near(q2, base[1], base[6], base[7])
    x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics_cs(arm, prm, cq1, sq1, cq2, sq2)
    v0 = J00 * qd1 + J01 * qd2
    v1 = J10 * qd1 + J11 * qd2
    v2 = J20 * qd1 + J21 * qd2
    fc0, fc1, fc2, fn = contact_force(env, x0, x1, x2, v0, v1, v2)
    fh0 = 0.0
    fh1 = 0.0
    fh2 = 0.0
    if plant[18] != 0.0:
        e0 = r[12] - x0
        e1 = r[13] - x1
        e2 = r[14] - x2
        w0 = r[15] - v0
        w1 = r[16] - v1
        w2 = r[17] - v2
        fh0 = (plant[19] * e0 + plant[20] * e1 + plant[21] * e2
               + plant[28] * w0 + plant[29] * w1 + plant[30] * w2)
        fh1 = (plant[22] * e0 + plant[23] * e1 + plant[24] * e2
               + plant[31] * w0 + plant[32] * w1 + plant[33] * w2)
        fh2 = (plant[25] * e0 + plant[26] * e1 + plant[27] * e2
               + plant[34] * w0 + plant[35] * w1 + plant[36] * w2)
    f0 = fc0 + fh0
    f1 = fc1 + fh1
    f2 = fc2 + fh2
    te1 = J00 * f0 + J10 * f1 + J20 * f2
    te2 = J01 * f0 + J11 * f1 + J21 * f2
    # link side (4.1): M qdd = tau + tau_ext - C qd - g
    m11, m12, m22, h1, h2 = dynamics_cs(arm, prm, cq1, sq1, cq2, sq2, qd1, qd2)
    g1, g2 = gravity_cs(arm, prm, cq1, sq1, cq2, sq2)
    r1 = tau1 + te1 - h1 - g1
    r2 = tau2 + te2 - h2 - g2
    idet = 1.0 / (m11 * m22 - m12 * m12)
    qdd1 = (m22 * r1 - m12 * r2) * idet
    qdd2 = (m11 * r2 - m12 * r1) * idet
    # controller, continuous (evaluated at this stage) or held (sampled)
    if held:
        tm1 = tmh1
        tm2 = tmh2
    else:
        ct1, st1 = sincos_near(th1, base[2], base[8], base[9])
        ct2, st2 = sincos_near(th2, base[3], base[10], base[11])
        tm1, tm2 = controller_torque_cs(arm, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2,
                                        thd1, thd2, tau1, tau2, ct1, st1, ct2, st2,
                                        base[2], base[3], base[8], base[9], base[10],
                                        base[11])
    lim1 = plant[16]
    lim2 = plant[17]
    if tm1 > lim1:
        tm1 = lim1
    elif tm1 < -lim1:
        tm1 = -lim1
    if tm2 > lim2:
        tm2 = lim2
    elif tm2 < -lim2:
        tm2 = -lim2
    # motor side (4.2): B thdd + tau = tau_m - tau_f
    thdd1 = (tm1 - _friction(plant, 0, thd1) - tau1) / b1
    thdd2 = (tm2 - _friction(plant, 1, thd2) - tau2) / b2
    # gain filter (5.1) driven by Q
    wn = ctrl[10]
    sdd = wn * wn * (Q - y[8]) - 2.0 * ctrl[11] * wn * y[9]
    return ((qd1, qd2, qdd1, qdd2, thd1, thd2, thdd1, thdd2, y[9], sdd),
            (tau1, tau2, tm1, tm2, x0, x1, x2, v0, v1, v2, -fc0, -fc1, -fc2, fn, fh0, fh1, fh2))


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _base(y):
    """Angles of the state ``y`` and their cosines and sines (see :func:`_rhs`)."""
    return (y[0], y[1], y[4], y[5], math.cos(y[0]), math.sin(y[0]), math.cos(y[1]),
            math.sin(y[1]), math.cos(y[4]), math.sin(y[4]), math.cos(y[5]), math.sin(y[5]))


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _normal_force(arm, prm, env, y, base):
    x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics_cs(arm, prm, base[4], base[5],
                                                             base[6], base[7])
    v0 = J00 * y[2] + J01 * y[3]
    v1 = J10 * y[2] + J11 * y[3]
    v2 = J20 * y[2] + J21 * y[3]
    return contact_force(env, x0, x1, x2, v0, v1, v2)[3]


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def simulate_kernel(arm, prm, plant_a, env_a, ctrl_a, gains, refs, y0, dt, n):
    """Integrate ``n - 1`` fixed steps of size ``dt`` from ``y0``.

    Parameters
    ----------
    arm : int
        Robot kernel id.
    prm, plant, env, ctrl : float64 arrays
        Robot, plant, environment and controller parameter vectors.
    gains : float64 array, shape (1 or n, 2, GAIN_NPARAM)
        Free (``[:, 0]``) and constrained (``[:, 1]``) gain sets, constant
        (first dimension 1) or per sample.
    refs : float64 array, shape (n, REF_NPARAM)
        References per sample, linearly interpolated at the stage times (the
        sampled controller sees them at its sampling instants only).
    y0 : float64 array, shape (NSTATE,)
    dt : float
        Step, s.
    n : int
        Number of samples (rows of the output).

    Returns
    -------
    out : float64 array, shape (n, NOUT)

    Notes
    -----
    The hysteresis switch ``Q`` is updated at the start of every step (every
    controller sample when sampled) from the normal force of the current
    state; the sampled controller's torque is the stage-1 torque of its
    sampling instant, held over the following stages and steps (zero-order
    hold).
    """
    out = np.empty((n, NOUT))
    P = np.zeros(26)
    P[:prm.shape[0]] = prm
    prm = (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11], P[12],
           P[13], P[14], P[15], P[16], P[17], P[18], P[19], P[20], P[21], P[22], P[23], P[24],
           P[25])
    # parameter vectors as tuples: passing arrays into the (inlined) helpers costs
    # atomic reference counting at every call
    plant = (plant_a[0], plant_a[1], plant_a[2], plant_a[3], plant_a[4], plant_a[5],
           plant_a[6], plant_a[7], plant_a[8], plant_a[9], plant_a[10], plant_a[11],
           plant_a[12], plant_a[13], plant_a[14], plant_a[15], plant_a[16], plant_a[17],
           plant_a[18], plant_a[19], plant_a[20], plant_a[21], plant_a[22], plant_a[23],
           plant_a[24], plant_a[25], plant_a[26], plant_a[27], plant_a[28], plant_a[29],
           plant_a[30], plant_a[31], plant_a[32], plant_a[33], plant_a[34], plant_a[35],
           plant_a[36])
    env = (env_a[0], env_a[1], env_a[2], env_a[3], env_a[4], env_a[5], env_a[6], env_a[7],
           env_a[8], env_a[9], env_a[10], env_a[11], env_a[12])
    ctrl = (ctrl_a[0], ctrl_a[1], ctrl_a[2], ctrl_a[3], ctrl_a[4], ctrl_a[5], ctrl_a[6],
           ctrl_a[7], ctrl_a[8], ctrl_a[9], ctrl_a[10], ctrl_a[11], ctrl_a[12])
    y = y0.copy()
    kk = np.zeros((6, NSTATE))
    a = np.array([[0.0, 0.0, 0.0, 0.0, 0.0],
                  [A21, 0.0, 0.0, 0.0, 0.0],
                  [A31, A32, 0.0, 0.0, 0.0],
                  [A41, A42, A43, 0.0, 0.0],
                  [A51, A52, A53, A54, 0.0],
                  [A61, A62, A63, A64, A65]])
    c = np.array([0.0, C2, C3, C4, C5, 1.0])
    b = np.array([B1, 0.0, B3, B4, B5, B6])
    transition = ctrl[4] != 0.0
    joint_refs = ctrl[0] == 0.0 or ctrl[0] == 2.0  # joint, joint-approximation laws
    hand = plant[18] != 0.0
    Q = ctrl[5]
    sampled = ctrl[6] != 0.0
    ratio = int(ctrl[7])
    fhi = ctrl[8]
    flo = ctrl[9]
    tmh1 = 0.0
    tmh2 = 0.0
    # constant gains without transition: blend once
    vary_gains = transition or gains.shape[0] > 1
    gn = _gains(gains, 0, 0.0, 0.0)
    for k in range(n):
        sample = k % ratio == 0
        base = _base(y)
        if transition and sample:
            fn = _normal_force(arm, prm, env, y, base)
            if Q == 0.0 and fn > fhi:
                Q = 1.0
            elif Q == 1.0 and fn <= flo:
                Q = 0.0
        for st in range(6):
            a0 = dt * a[st, 0]
            a1 = dt * a[st, 1]
            a2 = dt * a[st, 2]
            a3 = dt * a[st, 3]
            a4 = dt * a[st, 4]
            yt = (y[0] + a0 * kk[0, 0] + a1 * kk[1, 0] + a2 * kk[2, 0] + a3 * kk[3, 0]
                  + a4 * kk[4, 0],
                  y[1] + a0 * kk[0, 1] + a1 * kk[1, 1] + a2 * kk[2, 1] + a3 * kk[3, 1]
                  + a4 * kk[4, 1],
                  y[2] + a0 * kk[0, 2] + a1 * kk[1, 2] + a2 * kk[2, 2] + a3 * kk[3, 2]
                  + a4 * kk[4, 2],
                  y[3] + a0 * kk[0, 3] + a1 * kk[1, 3] + a2 * kk[2, 3] + a3 * kk[3, 3]
                  + a4 * kk[4, 3],
                  y[4] + a0 * kk[0, 4] + a1 * kk[1, 4] + a2 * kk[2, 4] + a3 * kk[3, 4]
                  + a4 * kk[4, 4],
                  y[5] + a0 * kk[0, 5] + a1 * kk[1, 5] + a2 * kk[2, 5] + a3 * kk[3, 5]
                  + a4 * kk[4, 5],
                  y[6] + a0 * kk[0, 6] + a1 * kk[1, 6] + a2 * kk[2, 6] + a3 * kk[3, 6]
                  + a4 * kk[4, 6],
                  y[7] + a0 * kk[0, 7] + a1 * kk[1, 7] + a2 * kk[2, 7] + a3 * kk[3, 7]
                  + a4 * kk[4, 7],
                  y[8] + a0 * kk[0, 8] + a1 * kk[1, 8] + a2 * kk[2, 8] + a3 * kk[3, 8]
                  + a4 * kk[4, 8],
                  y[9] + a0 * kk[0, 9] + a1 * kk[1, 9] + a2 * kk[2, 9] + a3 * kk[3, 9]
                  + a4 * kk[4, 9])
            r = _interp(refs, k, c[st], joint_refs, hand)
            if vary_gains:
                gn = _gains(gains, k, c[st], yt[8])
            held = sampled and (st > 0 or not sample)
            dy, obs = _rhs(arm, prm, plant, env, ctrl, gn, r, yt, Q, held, tmh1, tmh2, base)
            for j in range(NSTATE):
                kk[st, j] = dy[j]
            if st == 0:
                if sampled and sample:
                    tmh1 = obs[2]
                    tmh2 = obs[3]
                out[k, 0] = k * dt
                for j in range(8):
                    out[k, 1 + j] = y[j]
                for j in range(17):
                    out[k, 9 + j] = obs[j]
                out[k, 26] = Q
                out[k, 27] = y[8]
                if k == n - 1:
                    break
        if k == n - 1:
            break
        for j in range(NSTATE):
            acc = 0.0
            for i in range(6):
                acc += b[i] * kk[i, j]
            y[j] = y[j] + dt * acc
    return out
