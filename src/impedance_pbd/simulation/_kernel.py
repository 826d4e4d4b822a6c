"""The compiled closed-loop simulator: plant (4.1)-(4.5), environment,
controller and the fixed-step Dormand-Prince integrator in one numba loop.

State ``y`` (NSTATE = 10): ``q1 q2 qd1 qd2 theta1 theta2 thetad1 thetad2 s sd``,
the last two the gain filter (5.1) driven by the hysteresis switch ``Q``.

The plain-Python twin of this module is :mod:`impedance_pbd.simulation._reference`
(tested against it).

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
from impedance_pbd.control._kernels import controller_torque, dynamics, gravity, kinematics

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


@njit(cache=True, fastmath=False, inline="always")
def _interp(refs, k, c, out):
    """Linear interpolation of row ``k`` and ``k + 1`` at fraction ``c``."""
    m = refs.shape[1]
    if c == 0.0 or k + 1 >= refs.shape[0]:
        for j in range(m):
            out[j] = refs[k, j]
    else:
        for j in range(m):
            out[j] = refs[k, j] + c * (refs[k + 1, j] - refs[k, j])


@njit(cache=True, fastmath=False, inline="always")
def _gains(gains, k, c, s, out):
    """Gain set at sample ``k`` + ``c``: ``G_free + (G_con - G_free) s`` (5.1 blend)."""
    m = gains.shape[2]
    if gains.shape[0] == 1:
        for j in range(m):
            gf = gains[0, 0, j]
            out[j] = gf + (gains[0, 1, j] - gf) * s
    else:
        k1 = k + 1 if k + 1 < gains.shape[0] else k
        for j in range(m):
            gf = gains[k, 0, j] + c * (gains[k1, 0, j] - gains[k, 0, j])
            gc = gains[k, 1, j] + c * (gains[k1, 1, j] - gains[k, 1, j])
            out[j] = gf + (gc - gf) * s


@njit(cache=True, fastmath=False, inline="always")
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


@njit(cache=True, fastmath=False, inline="always")
def _rhs(arm, prm, plant, env, ctrl, gn, r, y, Q, held, tmh1, tmh2, dy, st, obs):
    """Closed-loop derivative into ``dy[st]``; ``obs`` receives the observed signals."""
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
    # controller, continuous (evaluated at this stage) or held (sampled)
    if held:
        tm1 = tmh1
        tm2 = tmh2
    else:
        tm1, tm2 = controller_torque(arm, prm, k1, k2, b1, b2, ctrl, gn, r, th1, th2,
                                     thd1, thd2, tau1, tau2)
    # end-effector, contact and hand forces on the robot, mapped by J^T (4.4)
    x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics(arm, prm, q1, q2)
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
    m11, m12, m22, h1, h2 = dynamics(arm, prm, q1, q2, qd1, qd2)
    g1, g2 = gravity(arm, prm, q1, q2)
    r1 = tau1 + te1 - h1 - g1
    r2 = tau2 + te2 - h2 - g2
    idet = 1.0 / (m11 * m22 - m12 * m12)
    qdd1 = (m22 * r1 - m12 * r2) * idet
    qdd2 = (m11 * r2 - m12 * r1) * idet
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
    dy[st, 0] = qd1
    dy[st, 1] = qd2
    dy[st, 2] = qdd1
    dy[st, 3] = qdd2
    dy[st, 4] = thd1
    dy[st, 5] = thd2
    dy[st, 6] = thdd1
    dy[st, 7] = thdd2
    dy[st, 8] = y[9]
    dy[st, 9] = sdd
    obs[0] = tau1
    obs[1] = tau2
    obs[2] = tm1
    obs[3] = tm2
    obs[4] = x0
    obs[5] = x1
    obs[6] = x2
    obs[7] = v0
    obs[8] = v1
    obs[9] = v2
    obs[10] = -fc0
    obs[11] = -fc1
    obs[12] = -fc2
    obs[13] = fn
    obs[14] = fh0
    obs[15] = fh1
    obs[16] = fh2


@njit(cache=True, fastmath=False, inline="always")
def _normal_force(arm, prm, env, y):
    x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics(arm, prm, y[0], y[1])
    v0 = J00 * y[2] + J01 * y[3]
    v1 = J10 * y[2] + J11 * y[3]
    v2 = J20 * y[2] + J21 * y[3]
    return contact_force(env, x0, x1, x2, v0, v1, v2)[3]


@njit(cache=True, fastmath=False)
def simulate_kernel(arm, prm, plant, env, ctrl, gains, refs, y0, dt, n):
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
    y = y0.copy()
    yt = np.empty(NSTATE)
    kk = np.zeros((6, NSTATE))
    obs = np.empty(17)
    r = np.empty(refs.shape[1])
    gn = np.empty(gains.shape[2])
    a = np.array([[0.0, 0.0, 0.0, 0.0, 0.0],
                  [A21, 0.0, 0.0, 0.0, 0.0],
                  [A31, A32, 0.0, 0.0, 0.0],
                  [A41, A42, A43, 0.0, 0.0],
                  [A51, A52, A53, A54, 0.0],
                  [A61, A62, A63, A64, A65]])
    c = np.array([0.0, C2, C3, C4, C5, 1.0])
    b = np.array([B1, 0.0, B3, B4, B5, B6])
    transition = ctrl[4] != 0.0
    Q = ctrl[5]
    sampled = ctrl[6] != 0.0
    ratio = int(ctrl[7])
    fhi = ctrl[8]
    flo = ctrl[9]
    tmh1 = 0.0
    tmh2 = 0.0
    # constant gains without transition: blend once
    vary_gains = transition or gains.shape[0] > 1
    _gains(gains, 0, 0.0, 0.0, gn)
    for k in range(n):
        sample = k % ratio == 0
        if transition and sample:
            fn = _normal_force(arm, prm, env, y)
            if Q == 0.0 and fn > fhi:
                Q = 1.0
            elif Q == 1.0 and fn <= flo:
                Q = 0.0
        for st in range(6):
            if st == 0:
                for j in range(NSTATE):
                    yt[j] = y[j]
            else:
                a0 = dt * a[st, 0]
                a1 = dt * a[st, 1]
                a2 = dt * a[st, 2]
                a3 = dt * a[st, 3]
                a4 = dt * a[st, 4]
                for j in range(NSTATE):
                    yt[j] = (y[j] + a0 * kk[0, j] + a1 * kk[1, j] + a2 * kk[2, j]
                             + a3 * kk[3, j] + a4 * kk[4, j])
            _interp(refs, k, c[st], r)
            if vary_gains:
                _gains(gains, k, c[st], yt[8], gn)
            held = sampled and (st > 0 or not sample)
            _rhs(arm, prm, plant, env, ctrl, gn, r, yt, Q, held, tmh1, tmh2, kk, st, obs)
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
