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
updates per call.  One exception, for compile time: :func:`_gains` (28
IR-inlined :func:`_blend`) is compiled once as a function of its own,
with the kernel's flags, instead of being inlined at both of its call sites;
it is called once per stage only when the gains vary, and its results are
the same bits (each entry ends in an addition, so no multiply-add can fuse
across the call).  Compiling the demo's kernel on a cold cache takes about
30 s of CPU instead of 40 (README, Performance).  Constant integer arguments
of a non-inlined kernel compile a ``Literal[int]`` specialisation each, so
none is passed one.  Scalar-style 2x2 algebra, no allocation inside the loop.
Per step: six closed-loop evaluations, each with the controller's fixed-point
iteration (five sequential gravity evaluations).  Sines and cosines: libm is
called four times per step, for the link and motor angles at the start of the
step (``_angles``); every other angle of the step (the stage angles, the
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
from numba import types as nbt
from numba.np.unsafe.ndarray import to_fixed_tuple

from impedance_pbd.contact._kernels import contact_force
from impedance_pbd.contact._models import ENV_NPARAM
from impedance_pbd.control._kernels import controller_torque_cs
from impedance_pbd.control._layouts import (
    C_FORCE_HIGH,
    C_FORCE_LOW,
    C_INITIAL_Q,
    C_LAW,
    C_OMEGA_N,
    C_RATIO,
    C_SAMPLED,
    C_TRANSITION,
    C_ZETA,
    CTRL_NPARAM,
    GAIN_NPARAM,
    R_HAND_X,
    R_HAND_XD,
    R_TH,
    R_THD,
    R_THDD,
    R_X,
    R_XD,
)
from impedance_pbd.robots._kernels import (
    LAB_ARM_NPARAM,
    SIM_ARM_NPARAM,
    dynamics_cs,
    gravity_cs,
    kinematics_cs,
    sincos_near,
)
from impedance_pbd.simulation._plant import (
    P_B,
    P_COULOMB,
    P_D,
    P_HAND,
    P_HAND_D,
    P_HAND_K,
    P_K,
    P_SMOOTHING_VELOCITY,
    P_STATIC,
    P_STRIBECK_VELOCITY,
    P_TORQUE_LIMIT,
    P_VISCOUS,
    PLANT_NPARAM,
)

NSTATE = 10
NOUT = 28

_V = nbt.Array(nbt.float64, 1, "C")
# The argument types of :func:`simulate_kernel` that ``simulation._runner.pack_inputs``
# produces (C-contiguous writable float64 arrays): the one specialisation a run
# compiles, which a first run may compile ahead (``simulate_kernel.compile(SIGNATURE)``,
# README, Performance / first run).
SIGNATURE = (nbt.int64, _V, _V, _V, _V, nbt.Array(nbt.float64, 3, "C"),
             nbt.Array(nbt.float64, 2, "C"), _V, nbt.float64, nbt.int64)
# the robot parameters are padded to the longest arm layout (one tuple type)
ARM_NPARAM = max(SIM_ARM_NPARAM, LAB_ARM_NPARAM)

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
    ``c``, as a tuple (REF_NPARAM).  The joint references (``theta_ref``,
    ``thetad_ref``) only if ``joint`` (joint and joint-approximation laws), the
    hand path only if ``hand``; zeros otherwise (unused then)."""
    k1 = k + 1 if (c != 0.0 and k + 1 < refs.shape[0]) else k
    th0 = th1 = thd0 = thd1 = 0.0
    if joint:
        th0 = _lerp(refs, k, k1, c, R_TH)
        th1 = _lerp(refs, k, k1, c, R_TH + 1)
        thd0 = _lerp(refs, k, k1, c, R_THD)
        thd1 = _lerp(refs, k, k1, c, R_THD + 1)
    hx0 = hx1 = hx2 = hv0 = hv1 = hv2 = 0.0
    if hand:
        hx0 = _lerp(refs, k, k1, c, R_HAND_X)
        hx1 = _lerp(refs, k, k1, c, R_HAND_X + 1)
        hx2 = _lerp(refs, k, k1, c, R_HAND_X + 2)
        hv0 = _lerp(refs, k, k1, c, R_HAND_XD)
        hv1 = _lerp(refs, k, k1, c, R_HAND_XD + 1)
        hv2 = _lerp(refs, k, k1, c, R_HAND_XD + 2)
    # in REF order: x_ref, xd_ref, theta_ref, thetad_ref, thetadd_ref, hand path
    return (_lerp(refs, k, k1, c, R_X), _lerp(refs, k, k1, c, R_X + 1),
            _lerp(refs, k, k1, c, R_X + 2), _lerp(refs, k, k1, c, R_XD),
            _lerp(refs, k, k1, c, R_XD + 1), _lerp(refs, k, k1, c, R_XD + 2),
            th0, th1, thd0, thd1, _lerp(refs, k, k1, c, R_THDD), _lerp(refs, k, k1, c, R_THDD + 1),
            hx0, hx1, hx2, hv0, hv1, hv2)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _blend(gains, k, k1, c, s, j, const):
    """Entry ``j`` of the gain set at sample ``k`` + ``c`` (``k1`` the next row):
    ``G_free + (G_con - G_free) s``, the (5.1) blend; ``const``: ``gains`` has
    one row (no interpolation)."""
    if const:
        return gains[0, 0, j] + (gains[0, 1, j] - gains[0, 0, j]) * s
    g = gains[k, 0, j] + c * (gains[k1, 0, j] - gains[k, 0, j])
    return g + (gains[k, 1, j] + c * (gains[k1, 1, j] - gains[k, 1, j]) - g) * s


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def _gains(gains, k, c, s):
    """The gain set at sample ``k`` + ``c`` as a tuple (GAIN_NPARAM) of
    :func:`_blend`; ``gains`` has 1 (constant) or n rows.  A tuple, not an
    array: its entries stay in registers and the unused ones are never
    computed."""
    const = gains.shape[0] == 1
    k1 = k + 1 if k + 1 < gains.shape[0] else k
    # entries 0 ... GAIN_NPARAM - 1 (checked at import below)
    return (_blend(gains, k, k1, c, s, 0, const), _blend(gains, k, k1, c, s, 1, const),
            _blend(gains, k, k1, c, s, 2, const), _blend(gains, k, k1, c, s, 3, const),
            _blend(gains, k, k1, c, s, 4, const), _blend(gains, k, k1, c, s, 5, const),
            _blend(gains, k, k1, c, s, 6, const), _blend(gains, k, k1, c, s, 7, const),
            _blend(gains, k, k1, c, s, 8, const), _blend(gains, k, k1, c, s, 9, const),
            _blend(gains, k, k1, c, s, 10, const), _blend(gains, k, k1, c, s, 11, const),
            _blend(gains, k, k1, c, s, 12, const), _blend(gains, k, k1, c, s, 13, const),
            _blend(gains, k, k1, c, s, 14, const), _blend(gains, k, k1, c, s, 15, const),
            _blend(gains, k, k1, c, s, 16, const), _blend(gains, k, k1, c, s, 17, const),
            _blend(gains, k, k1, c, s, 18, const), _blend(gains, k, k1, c, s, 19, const),
            _blend(gains, k, k1, c, s, 20, const), _blend(gains, k, k1, c, s, 21, const),
            _blend(gains, k, k1, c, s, 22, const), _blend(gains, k, k1, c, s, 23, const),
            _blend(gains, k, k1, c, s, 24, const), _blend(gains, k, k1, c, s, 25, const),
            _blend(gains, k, k1, c, s, 26, const), _blend(gains, k, k1, c, s, 27, const))


if GAIN_NPARAM != 28:  # pragma: no cover - a layout change must extend _gains' tuple
    raise ImportError(f"simulation._kernel._gains lists 28 gain entries, GAIN has {GAIN_NPARAM}")


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _friction(plant, i, w):
    """Motor friction of joint ``i`` (0/1) at speed ``w`` (see MotorFriction)."""
    fv = plant[P_VISCOUS + i]
    fc = plant[P_COULOMB + i]
    fs = plant[P_STATIC + i]
    if fc == 0.0 and fs == 0.0:
        return fv * w
    vs = plant[P_STRIBECK_VELOCITY + i]
    level = fc + (fs - fc) * math.exp(-(w / vs) * (w / vs))
    return fv * w + level * math.tanh(w / plant[P_SMOOTHING_VELOCITY + i])


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _derivative(arm, prm, plant, env, ctrl, gn, r, y, Q, held, tmh1, tmh2, base):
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
    k1 = plant[P_K]
    k2 = plant[P_K + 1]
    b1 = plant[P_B]
    b2 = plant[P_B + 1]
    # joint torque (4.3)/(4.5)
    tau1 = k1 * (th1 - q1) + plant[P_D] * (thd1 - qd1)
    tau2 = k2 * (th2 - q2) + plant[P_D + 1] * (thd2 - qd2)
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
    if plant[P_HAND] != 0.0:  # virtual hand: K_h (x_h - x) + D_h (xd_h - xd)
        e0 = r[R_HAND_X] - x0
        e1 = r[R_HAND_X + 1] - x1
        e2 = r[R_HAND_X + 2] - x2
        w0 = r[R_HAND_XD] - v0
        w1 = r[R_HAND_XD + 1] - v1
        w2 = r[R_HAND_XD + 2] - v2
        hk = P_HAND_K
        hd = P_HAND_D
        fh0 = (plant[hk] * e0 + plant[hk + 1] * e1 + plant[hk + 2] * e2
               + plant[hd] * w0 + plant[hd + 1] * w1 + plant[hd + 2] * w2)
        fh1 = (plant[hk + 3] * e0 + plant[hk + 4] * e1 + plant[hk + 5] * e2
               + plant[hd + 3] * w0 + plant[hd + 4] * w1 + plant[hd + 5] * w2)
        fh2 = (plant[hk + 6] * e0 + plant[hk + 7] * e1 + plant[hk + 8] * e2
               + plant[hd + 6] * w0 + plant[hd + 7] * w1 + plant[hd + 8] * w2)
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
    lim1 = plant[P_TORQUE_LIMIT]
    lim2 = plant[P_TORQUE_LIMIT + 1]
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
    wn = ctrl[C_OMEGA_N]
    sdd = wn * wn * (Q - y[8]) - 2.0 * ctrl[C_ZETA] * wn * y[9]
    return ((qd1, qd2, qdd1, qdd2, thd1, thd2, thdd1, thdd2, y[9], sdd),
            (tau1, tau2, tm1, tm2, x0, x1, x2, v0, v1, v2, -fc0, -fc1, -fc2, fn, fh0, fh1, fh2))


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _angles(y):
    """Angles of the state ``y`` and their cosines and sines (see :func:`_derivative`)."""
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


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def _stage_state(y, kk, dt, a, st):
    """The Dormand-Prince stage state ``y + dt sum_j a[st, j] k_j`` as a tuple (NSTATE)."""
    a0 = dt * a[st, 0]
    a1 = dt * a[st, 1]
    a2 = dt * a[st, 2]
    a3 = dt * a[st, 3]
    a4 = dt * a[st, 4]
    return (y[0] + a0 * kk[0, 0] + a1 * kk[1, 0] + a2 * kk[2, 0] + a3 * kk[3, 0]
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
    # parameter vectors as tuples: passing arrays into the (inlined) helpers costs
    # atomic reference counting at every call
    P = np.zeros(ARM_NPARAM)
    for i in range(prm.shape[0]):  # a slice assignment would compile a shape check
        P[i] = prm[i]
    prm = to_fixed_tuple(P, ARM_NPARAM)
    plant = to_fixed_tuple(plant_a, PLANT_NPARAM)
    env = to_fixed_tuple(env_a, ENV_NPARAM)
    ctrl = to_fixed_tuple(ctrl_a, CTRL_NPARAM)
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
    transition = ctrl[C_TRANSITION] != 0.0
    law = ctrl[C_LAW]
    joint_refs = law == 0.0 or law == 2.0  # joint, joint-approximation laws
    hand = plant[P_HAND] != 0.0
    Q = ctrl[C_INITIAL_Q]
    sampled = ctrl[C_SAMPLED] != 0.0
    ratio = int(ctrl[C_RATIO])
    fhi = ctrl[C_FORCE_HIGH]
    flo = ctrl[C_FORCE_LOW]
    tmh1 = 0.0
    tmh2 = 0.0
    # constant gains without transition: blend once
    vary_gains = transition or gains.shape[0] > 1
    gn = _gains(gains, n * 0, 0.0, 0.0)  # n * 0: no Literal[int](0) specialisation
    for k in range(n):
        sample = k % ratio == 0
        base = _angles(y)
        if transition and sample:
            fn = _normal_force(arm, prm, env, y, base)
            if Q == 0.0 and fn > fhi:
                Q = 1.0
            elif Q == 1.0 and fn <= flo:
                Q = 0.0
        for st in range(6):
            yt = _stage_state(y, kk, dt, a, st)
            r = _interp(refs, k, c[st], joint_refs, hand)
            if vary_gains:
                gn = _gains(gains, k, c[st], yt[8])
            held = sampled and (st > 0 or not sample)
            dy, obs = _derivative(arm, prm, plant, env, ctrl, gn, r, yt, Q, held, tmh1, tmh2, base)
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
