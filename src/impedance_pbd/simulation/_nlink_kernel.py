"""Compiled n-joint flexible-joint closed loop (numba), the fast path of :func:`simulate_nlink`.

The same model, law and integrator as the Pinocchio-in-the-loop path of
:mod:`impedance_pbd.simulation._nlink`, step for step (tests/test_nlink_kernel.py
checks the two trajectories agree to 1e-9):

* plant (4.1)-(4.5) per joint: ``tau = K (theta - q) + D (thetad - qd)``,
  ``qdd = M^{-1} (tau + J^T f - C qd - g)`` by the compiled chain
  (:mod:`impedance_pbd.robots._chain`: the articulated-body algorithm),
  ``thetadd = (tau_m - tau_f(thetad) - tau) / B``;
* contact: a plane with Kelvin-Voigt or Hunt-Crossley normal force and
  regularised Coulomb friction; the virtual hand's spring-damper;
* controller: the 6-D Cartesian impedance law at ``q_bar(theta)`` with the
  null-space term and joint-torque feedback (4.9)
  (:func:`impedance_pbd.control.cartesian_input_n`), or zero-gravity mode,
  sampled every ``ratio`` steps with zero-order hold or continuous;
* fixed-step Dormand-Prince (ode5), tableau of
  :data:`impedance_pbd.simulation.DORMAND_PRINCE`.

One numba specialisation (every argument a float64/int64 array of fixed rank,
optional inputs as flags plus dummy arrays), cached on disk.  numba keys a cached
function on the hash of its own file only; this module's cache is keyed also on
that of :mod:`impedance_pbd.robots._chain`, whose kernels are compiled into it
(:mod:`impedance_pbd.simulation._nlink_cache`), so an edit of the chain alone
recompiles it.  (With ``NUMBA_CACHE_LOCATOR_CLASSES`` set, numba's own keys: delete
this module's ``__pycache__/_nlink_kernel*`` entries after editing the chain.)

Named steps (``_q_bar``, ``_task_wrench``, ``_stage_kinematics``, ...) are inlined
into their caller at numba's IR level (``inline="always"``; each takes at most 30
arguments, beyond which CPython passes ``*args``, which numba cannot inline).

Speed (docs/theory.md §3.4, §4.8): the step loop allocates nothing and creates no
array views, so it runs without reference counting; q_bar(theta) by chord-Newton
steps with the previous call's LU of ``I + K^{-1} dg/dq``; the null-space projector
from one Cholesky factor of ``Jt Jt^T`` per call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from impedance_pbd.robots import _chain
from impedance_pbd.robots._chain import (
    JIT_OPTIONS,
    _body_masses,
    chain_fk_sc,
    chain_gravity,
    chain_gravity_jacobian,
    chain_jacobian,
    cholesky_substitute,
    shifted_sin_cos,
)
from impedance_pbd.simulation._nlink_cache import key_cache_on

__all__ = ["run_nlink_kernel", "FLAG_INDEX"]

# before the decorators below: their cache is keyed on the chain's source too
key_cache_on(__file__, (_chain.__file__,))

_jit = njit(**JIT_OPTIONS)
#: the named steps of the controller and the step loop: inlined into their caller at
#: numba's IR level (as if written there; a call with its dozens of array arguments
#: would cost ~14 % of the step, measured)
_inline = njit(inline="always", **JIT_OPTIONS)
#: the chain's kernels called only by the plant's stage, inlined likewise (their Python
#: source compiled into the stage: 5 % of the sampled step, no compile time; the others
#: are called from the law too, where inlined copies would cost seconds of compiling)
_aba_inline = _inline(_chain.chain_aba.py_func)
_body_inertias_inline = _inline(_chain._body_inertias.py_func)

#: Positions of the integer options in the kernel's flag array.
FLAG_INDEX = {name: i for i, name in enumerate((
    "cartesian", "sampled", "ratio", "iterations", "orientation", "nullspace", "null_k",
    "env", "hunt_crossley", "unilateral", "hand", "has_xd", "has_stiffness", "has_damping",
    "has_hand_velocity", "friction"))}


@_jit
def _lu_factor(n, A, piv):
    """``P A = L U`` in place (unit ``L`` below the diagonal, ``U`` on and above), partial
    pivoting; ``piv`` (n,) int64 receives the rows of ``A`` in pivot order."""
    for i in range(n):
        piv[i] = i
    for c in range(n):
        p = c
        big = abs(A[c, c])
        for r in range(c + 1, n):
            if abs(A[r, c]) > big:
                big = abs(A[r, c])
                p = r
        if p != c:
            for k in range(n):
                A[c, k], A[p, k] = A[p, k], A[c, k]
            piv[c], piv[p] = piv[p], piv[c]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            A[r, c] = f
            for k in range(c + 1, n):
                A[r, k] -= f * A[c, k]


@_jit
def _lu_solve(n, A, piv, b, x):
    """``x = A^{-1} b`` (n,) from :func:`_lu_factor`'s ``A``, ``piv``."""
    for i in range(n):
        s = b[piv[i]]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]


@_jit
def _lu_solve_t(n, A, piv, B, m, y):
    """``B = A^{-T} B`` in place (B (n, m), m <= 6) from :func:`_lu_factor`'s ``A``,
    ``piv``; ``y`` (n, 6) is work space.  ``A^T = U^T L^T P``: forward with ``U^T``,
    backward with ``L^T``, then the rows back through ``piv`` (all columns at once)."""
    for i in range(n):
        for k in range(m):
            y[i, k] = B[i, k]
        for j in range(i):
            f = A[j, i]
            for k in range(m):
                y[i, k] -= f * y[j, k]
        d = A[i, i]
        for k in range(m):
            y[i, k] /= d
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            f = A[j, i]
            for k in range(m):
                y[i, k] -= f * y[j, k]
    for i in range(n):
        for k in range(m):
            B[piv[i], k] = y[i, k]


@_jit
def _gram_cholesky(n, m, Bm, L):
    """Lower Cholesky factor ``L[:m, :m]`` of ``Jt Jt^T`` with ``Jt^T = Bm[:, :m]`` (n, m)."""
    for a in range(m):
        for b in range(a + 1):
            s = 0.0
            for i in range(n):
                s += Bm[i, a] * Bm[i, b]
            for k in range(b):
                s -= L[a, k] * L[b, k]
            L[a, b] = np.sqrt(s) if a == b else s / L[b, b]


@_jit
def _project_chol(n, m, Bm, L, v, out, y):
    """``out = v - Jt^T (Jt Jt^T)^{-1} Jt v`` (n,) from :func:`_gram_cholesky`'s ``L``;
    ``y`` (m,) is work space."""
    for a in range(m):
        s = 0.0
        for i in range(n):
            s += Bm[i, a] * v[i]
        y[a] = s
    cholesky_substitute(m, L, y, y)
    for i in range(n):
        s = 0.0
        for a in range(m):
            s += Bm[i, a] * y[a]
        out[i] = v[i] - s


@_jit
def _quat_error(R, Rr):
    """Unit quaternion ``(eta, eps0, eps1, eps2)`` of ``Rr^T R`` with eta >= 0 (Shepperd),
    as :func:`impedance_pbd.control.quaternion_error`."""
    e00 = Rr[0, 0] * R[0, 0] + Rr[1, 0] * R[1, 0] + Rr[2, 0] * R[2, 0]
    e01 = Rr[0, 0] * R[0, 1] + Rr[1, 0] * R[1, 1] + Rr[2, 0] * R[2, 1]
    e02 = Rr[0, 0] * R[0, 2] + Rr[1, 0] * R[1, 2] + Rr[2, 0] * R[2, 2]
    e10 = Rr[0, 1] * R[0, 0] + Rr[1, 1] * R[1, 0] + Rr[2, 1] * R[2, 0]
    e11 = Rr[0, 1] * R[0, 1] + Rr[1, 1] * R[1, 1] + Rr[2, 1] * R[2, 1]
    e12 = Rr[0, 1] * R[0, 2] + Rr[1, 1] * R[1, 2] + Rr[2, 1] * R[2, 2]
    e20 = Rr[0, 2] * R[0, 0] + Rr[1, 2] * R[1, 0] + Rr[2, 2] * R[2, 0]
    e21 = Rr[0, 2] * R[0, 1] + Rr[1, 2] * R[1, 1] + Rr[2, 2] * R[2, 1]
    e22 = Rr[0, 2] * R[0, 2] + Rr[1, 2] * R[1, 2] + Rr[2, 2] * R[2, 2]
    tr = e00 + e11 + e22
    best, i = tr, 0
    if e00 > best:
        best, i = e00, 1
    if e11 > best:
        best, i = e11, 2
    if e22 > best:
        best, i = e22, 3
    if i == 0:
        eta = 0.5 * np.sqrt(max(1.0 + tr, 0.0))
        s = 0.25 / eta
        x, y, zq = s * (e21 - e12), s * (e02 - e20), s * (e10 - e01)
    elif i == 1:
        x = 0.5 * np.sqrt(max(1.0 + 2.0 * e00 - tr, 0.0))
        s = 0.25 / x
        eta, y, zq = s * (e21 - e12), s * (e10 + e01), s * (e20 + e02)
    elif i == 2:
        y = 0.5 * np.sqrt(max(1.0 + 2.0 * e11 - tr, 0.0))
        s = 0.25 / y
        eta, zq, x = s * (e02 - e20), s * (e21 + e12), s * (e01 + e10)
    else:
        zq = 0.5 * np.sqrt(max(1.0 + 2.0 * e22 - tr, 0.0))
        s = 0.25 / zq
        eta, x, y = s * (e10 - e01), s * (e02 + e20), s * (e12 + e21)
    if eta < 0.0:
        return -eta, -x, -y, -zq
    return eta, x, y, zq


@_inline
def _gravity_at(ch, n, qr, sr, cr, qb, sq, cq, R, o, z, xe, Re, I6, gq, w):
    """Kinematics and gravity torque ``gq = g(q)`` (n,) N m at ``q = qb[:n]``, the sines
    and cosines by angle addition from those (``sr``, ``cr``) of the step's link angles
    ``qr``, which q_bar is near (K^{-1} tau away); no array views (each would cost
    reference counting)."""
    shifted_sin_cos(n, sr, cr, qr, qb, sq, cq)
    chain_fk_sc(ch, n, sq, cq, R, o, z, xe, Re)
    _body_masses(ch, n, R, o, I6)
    chain_gravity(ch, n, o, z, I6, gq, w)


@_inline
def _q_bar(ch, n, fl, jp, th, qr, sr, cr, sq, cq, R, o, z, xe, Re, I6, gq, w, Af, piv, u, qb,
           qn):
    """q_bar(theta) (5.10)-(5.11) into ``qb[:n]`` (docs/theory.md §4.8), leaving the
    kinematics and ``gq = g(q_bar)`` of the last evaluation in the work arrays.

    The fixed point ``q = theta - K^{-1} g(q)``; the convergent iteration starts from the
    previous call's q_bar (``qb[n:]`` holds that call's theta: the guess is
    ``q_bar + theta - theta_prev``; the same fixed point).
    """
    if fl[3] >= 0 or not np.isfinite(qb[0]):
        for i in range(n):
            qb[i] = th[i]
    else:
        for i in range(n):
            qb[i] += th[i] - qb[n + i]
    for i in range(n):
        qb[n + i] = th[i]
    # to convergence (fl[3] < 0): chord-Newton steps q -= A_prev^{-1} (q - theta +
    # K^{-1} g(q)) with the previous call's A = I + K^{-1} dg/dq (LU in Af, piv; plain
    # fixed point before the first) until a step is below 1e-14 rad (the reference's
    # test), at most 100; else fl[3] plain fixed-point iterations (gravity_iterations), as
    # the reference.  Either ends with the kinematics at the final q_bar; one evaluation
    # site, so its kernels are inlined once.
    last = fl[3] if fl[3] >= 0 else 100
    for it in range(last + 1):
        _gravity_at(ch, n, qr, sr, cr, qb, sq, cq, R, o, z, xe, Re, I6, gq, w)
        if it == last:
            return
        if fl[3] >= 0:
            for i in range(n):
                qb[i] = th[i] - gq[i] / jp[0, i]
            continue
        for i in range(n):
            u[i] = qb[i] - th[i] + gq[i] * jp[8, i]
        if piv[0] >= 0:
            _lu_solve(n, Af, piv, u, qn)
        else:
            for i in range(n):
                qn[i] = u[i]
        big = 0.0
        for i in range(n):
            big = max(big, abs(qn[i]))
        if big < 1e-14:
            return
        for i in range(n):
            qb[i] -= qn[i]


@_inline
def _task_wrench(fl, g33, k, c, xe, Re, wv, xr_all, xdr_all, Ks, Ds, Rr, S):
    """The Cartesian impedance wrench ``S[2] = [F; m]`` (6,) N, N m at step ``k`` +
    fraction ``c`` from the task velocity ``wv`` (6,) (cartesian_input_n); ``S[0]``,
    ``S[1]``, ``S[3]`` receive the position error, the velocity error and ``K_o eps``."""
    N = xr_all.shape[0]
    kk = min(k + 1, N - 1)
    S[2, 3] = S[2, 4] = S[2, 5] = 0.0
    for a in range(3):
        S[0, a] = xe[a] - (xr_all[k, a] + c * (xr_all[kk, a] - xr_all[k, a]))
        xd_a = 0.0
        if fl[11] == 1:
            xd_a = xdr_all[k, a] + c * (xdr_all[kk, a] - xdr_all[k, a])
        S[1, a] = wv[a] - xd_a
    for a in range(3):
        s = 0.0
        for b in range(3):
            if fl[12] == 1:
                kx = Ks[k, a, b] + c * (Ks[kk, a, b] - Ks[k, a, b])
            else:
                kx = g33[0, a, b]
            if fl[13] == 1:
                dx = Ds[k, a, b] + c * (Ds[kk, a, b] - Ds[k, a, b])
            else:
                dx = g33[1, a, b]
            s += -kx * S[0, b] - dx * S[1, b]
        S[2, a] = s
    if fl[4] == 1:
        eta, ex, ey, ez = _quat_error(Re, Rr)
        for a in range(3):
            S[3, a] = g33[2, a, 0] * ex + g33[2, a, 1] * ey + g33[2, a, 2] * ez
        # t = 2 (eta I - [eps]) K_o eps
        k0, k1, k2 = S[3, 0], S[3, 1], S[3, 2]
        t0 = 2.0 * (eta * k0 - (ey * k2 - ez * k1))
        t1 = 2.0 * (eta * k1 - (ez * k0 - ex * k2))
        t2 = 2.0 * (eta * k2 - (ex * k1 - ey * k0))
        for a in range(3):
            S[2, 3 + a] = (-(Re[a, 0] * t0 + Re[a, 1] * t1 + Re[a, 2] * t2)
                        - (g33[3, a, 0] * wv[3] + g33[3, a, 1] * wv[4]
                           + g33[3, a, 2] * wv[5]))


@_inline
def _j_bar_transpose(ch, n, jp, o, z, xe, w, G, J, Af, piv, Bm, W6):
    """``Bm = J_bar^T = A^{-T} J^T`` (n, 6) at q_bar, ``A = I + K^{-1} dg/dq`` (5.11), after
    :func:`_q_bar`; A's LU is kept in ``Af``, ``piv`` for the next call's chord steps."""
    chain_gravity_jacobian(ch, n, z, w, G)
    chain_jacobian(n, o, z, xe, J)
    for i in range(n):
        for j in range(n):
            Af[i, j] = G[i, j] * jp[8, i] + (1.0 if i == j else 0.0)
        for r in range(6):
            Bm[i, r] = J[r, i]
    _lu_factor(n, Af, piv)
    _lu_solve_t(n, Af, piv, Bm, 6, W6)


@_inline
def _nullspace_torque(n, fl, gn, th, thd, Bm, Y, qn, wv, P, u):
    """Add the null-space term ``P (-D_n thetad - K_n (theta - theta_n))`` to ``u`` (n,)
    N m, ``P v = v - Jt^T (Jt Jt^T)^{-1} Jt v`` with ``Jt = J_bar[:m]`` (never formed; one
    Cholesky factor of ``Jt Jt^T``); ``wv[:m]`` is work space."""
    m = 6 if fl[4] == 1 else 3
    _gram_cholesky(n, m, Bm, Y)
    _project_chol(n, m, Bm, Y, thd, qn, wv)
    for i in range(n):
        qn[i] = -gn[1, i] * qn[i]
        if fl[6] == 1:
            qn[i] -= gn[0, i] * (th[i] - gn[2, i])
    _project_chol(n, m, Bm, Y, qn, P, wv)
    for i in range(n):
        u[i] += P[i]


@_jit
def _control(ch, n, fl, jp, g33, gn, k, c, th, thd, qr, sr, cr, sq, cq, tau, xr_all, xdr_all, Ks,
             Ds, Rr, tau_m, R, o, z, xe, Re, I6, gq, w, G, J, Af, piv, Bm, W6, u, qb, qn, wv,
             P, Y, S):
    """Motor torque of the law at step ``k`` + fraction ``c`` (cartesian_input_n and
    motor_torque_n, clipped to the torque limit), into ``tau_m``: gravity compensation
    at q_bar(theta) (:func:`_q_bar`), the 6-D law ``J_bar^T [F; m]`` (:func:`_task_wrench`)
    with the null-space term, and the joint-torque feedback (4.9)."""
    _q_bar(ch, n, fl, jp, th, qr, sr, cr, sq, cq, R, o, z, xe, Re, I6, gq, w, Af, piv, u, qb, qn)
    for i in range(n):
        u[i] = gq[i]
    if fl[0] == 1:
        _j_bar_transpose(ch, n, jp, o, z, xe, w, G, J, Af, piv, Bm, W6)
        for r in range(6):  # the task velocity J_bar thetad
            s = 0.0
            for i in range(n):
                s += Bm[i, r] * thd[i]
            wv[r] = s
        _task_wrench(fl, g33, k, c, xe, Re, wv, xr_all, xdr_all, Ks, Ds, Rr, S)
        for i in range(n):
            s = 0.0
            for r in range(6):
                s += Bm[i, r] * S[2, r]
            u[i] += s
        if fl[5] == 1:
            _nullspace_torque(n, fl, gn, th, thd, Bm, Y, qn, wv, P, u)
    for i in range(n):
        r = jp[3, i]
        v = r * u[i] + (1.0 - r) * tau[i]
        lim = jp[4, i]
        tau_m[i] = min(max(v, -lim), lim)


@_jit
def _contact(ep, fl, x, xd, f):
    """Reaction of the plane on the end-effector into ``f`` (3,), N; returns the normal
    force, N (Environment.force_on_robot for one sample)."""
    f[0] = f[1] = f[2] = 0.0
    nx, ny, nz = ep[3], ep[4], ep[5]
    delta = (ep[0] - x[0]) * nx + (ep[1] - x[1]) * ny + (ep[2] - x[2]) * nz
    if delta < 0.0:
        return 0.0
    vn = xd[0] * nx + xd[1] * ny + xd[2] * nz
    if fl[8] == 1:
        de = delta ** ep[8]
        fn = ep[6] * de - ep[7] * de * vn
    else:
        fn = ep[6] * delta - ep[7] * vn
    if fl[9] == 1 and fn < 0.0:
        fn = 0.0
    f[0], f[1], f[2] = fn * nx, fn * ny, fn * nz
    if ep[9] > 0.0:
        v0, v1, v2 = xd[0] - vn * nx, xd[1] - vn * ny, xd[2] - vn * nz
        s = ep[9] * fn / np.sqrt(v0 * v0 + v1 * v1 + v2 * v2 + ep[10])
        f[0] -= s * v0
        f[1] -= s * v1
        f[2] -= s * v2
    return fn


@_jit
def run_nlink_kernel(ch, n, fl, jp, g33, gn, ep, xr, xdr, Ks, Ds, Rr, hp, hv, y0, dt,
                     ca, cb, out_n, out_3, rot, f_n):
    """Integrate the closed loop over ``xr.shape[0]`` steps; returns -1, or the step at
    which the state stopped being finite.

    ``out_n`` (6, N, n): q, qd, theta, thetad, tau, tau_m; ``out_3`` (4, N, 3): x, xd,
    f_env, f_hand; ``rot`` (N, 3, 3); ``f_n`` (N,).
    """
    ny = 4 * n
    R, o, z = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
    xe, Re, I6 = np.empty(3), np.empty((3, 3)), np.empty((n, 13))
    h = np.empty(n)
    gq, w, G, J = np.empty(n), np.empty((n, 3)), np.empty((n, n)), np.empty((6, n))
    Af, Bm, u, qn = np.empty((n, n)), np.empty((n, 6)), np.empty(n), np.empty(n)
    piv = np.full(n, -1, dtype=np.int64)  # A's LU pivots; -1: no factor yet
    W6 = np.empty((n, 6))
    qb = np.full(2 * n, np.nan)  # q_bar and theta of the previous control call
    IA, pA, cA, UA, du = (np.empty((n, 21)), np.empty((n, 6)), np.empty((n, 6)),
                          np.empty((n, 6)), np.empty((n, 2)))
    wv, P, Y, S = np.empty(6), np.empty(n), np.empty((6, 7)), np.empty((6, 6))
    s0, c0, sq, cq = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    # the state's parts as arrays of their own (views would cost reference counting)
    q0, q, qd, th, thd = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    xd, fc, fh = np.empty(3), np.empty(3), np.empty(3)
    ks = np.empty((6, ny))
    y = y0.copy()
    yi = np.empty(ny)
    tau, tau_m, held, qdd = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    return _steps(ch, n, fl, jp, g33, gn, ep, xr, xdr, Ks, Ds, Rr, hp, hv, dt, ca, cb, out_n,
                  out_3, rot, f_n, y, R, o, z, xe, Re, I6, h, gq, w, G, J, Af, piv, Bm, W6, u,
                  qb, qn, IA, pA, cA, UA, du, wv, P, Y, S, s0, c0, sq, cq, q0, q, qd, th, thd,
                  xd, fc, fh, ks, yi, tau, tau_m, held, qdd)


@_inline
def _stage_state(n, st, y, dt, ca, ks, yi, jp, q, qd, th, thd, tau):
    """Dormand-Prince stage ``st``'s state ``yi = y + dt sum_m a_sm k_m`` (4n,) (the sum over
    contiguous rows, vectorised), split into ``q``, ``qd``, ``th``, ``thd`` (n,) with the
    joint torque ``tau = K (theta - q) + D (thetad - qd)`` (4.2)."""
    ny = 4 * n
    if st == 0:
        for j in range(ny):
            yi[j] = y[j]
    else:
        for j in range(ny):
            yi[j] = 0.0
        for m in range(st):
            a_sm = ca[st, m]
            for j in range(ny):
                yi[j] += a_sm * ks[m, j]
        for j in range(ny):
            yi[j] = y[j] + dt * yi[j]
    for i in range(n):
        q[i], qd[i], th[i], thd[i] = yi[i], yi[n + i], yi[2 * n + i], yi[3 * n + i]
        tau[i] = jp[0, i] * (th[i] - q[i]) + jp[1, i] * (thd[i] - qd[i])


@_inline
def _hand_force(fl, g33, hp, hv, k, c, xe, xd, S, fh):
    """The virtual hand's spring-damper force on the end-effector into ``fh`` (3,) N at
    step ``k`` + fraction ``c`` (HandGuide)."""
    N = hp.shape[0]
    for a in range(3):
        if c == 0.0 or k + 1 >= N:
            p = hp[k, a]
        else:
            p = hp[k, a] + c * (hp[k + 1, a] - hp[k, a])
        S[0, a] = p - xe[a]
        S[1, a] = (hv[k, a] if fl[14] == 1 else 0.0) - xd[a]
    for a in range(3):
        fh[a] = (g33[4, a, 0] * S[0, 0] + g33[4, a, 1] * S[0, 1] + g33[4, a, 2] * S[0, 2]
                 + g33[5, a, 0] * S[1, 0] + g33[5, a, 1] * S[1, 1] + g33[5, a, 2] * S[1, 2])


@_inline
def _stage_kinematics(ch, n, s0, c0, q0, q, qd, sq, cq, R, o, z, xe, Re, I6, J, xd):
    """Kinematics, body inertias, Jacobian ``J`` (6, n) and end-effector velocity ``xd``
    (3,) m/s at the stage's ``q``, ``qd`` (the sines and cosines by angle addition from
    the step's ``s0``, ``c0`` at ``q0``)."""
    shifted_sin_cos(n, s0, c0, q0, q, sq, cq)
    chain_fk_sc(ch, n, sq, cq, R, o, z, xe, Re)
    _body_inertias_inline(ch, n, R, o, I6)
    chain_jacobian(n, o, z, xe, J)
    for a in range(3):
        s = 0.0
        for i in range(n):
            s += J[a, i] * qd[i]
        xd[a] = s


@_inline
def _external_force(fl, g33, ep, hp, hv, k, c, xe, xd, S, fc, fh):
    """The plane's reaction ``fc`` and the hand's force ``fh`` (3,) N on the end-effector;
    returns the normal force, N."""
    fn = 0.0
    fc[0] = fc[1] = fc[2] = 0.0
    fh[0] = fh[1] = fh[2] = 0.0
    if fl[7] == 1:
        fn = _contact(ep, fl, xe, xd, fc)
    if fl[10] == 1:
        _hand_force(fl, g33, hp, hv, k, c, xe, xd, S, fh)
    return fn


@_inline
def _derivative_row(n, fl, jp, st, qd, qdd, thd, tau, tau_m, ks):
    """``ks[st] = [qd; qdd; thetad; thetadd]`` (4n,), the motor equation
    ``thetadd = (tau_m - tau_f(thetad) - tau) / B`` (4.3) with motor friction."""
    for i in range(n):
        ks[st, i] = qd[i]
        ks[st, n + i] = qdd[i]
        ks[st, 2 * n + i] = thd[i]
        fr = 0.0
        if fl[15] == 1:
            fr = jp[5, i] * thd[i] + jp[6, i] * np.tanh(thd[i] / jp[7, i])
        ks[st, 3 * n + i] = (tau_m[i] - fr - tau[i]) / jp[2, i]


@_inline
def _record(n, k, q, qd, th, thd, tau, tau_m, xe, xd, fc, fh, Re, fn, out_n, out_3, rot, f_n):
    """Step ``k``'s outputs (its first stage's state, torques, pose and forces)."""
    for i in range(n):
        out_n[0, k, i] = q[i]
        out_n[1, k, i] = qd[i]
        out_n[2, k, i] = th[i]
        out_n[3, k, i] = thd[i]
        out_n[4, k, i] = tau[i]
        out_n[5, k, i] = tau_m[i]
    for a in range(3):
        out_3[0, k, a] = xe[a]
        out_3[1, k, a] = xd[a]
        out_3[2, k, a] = -fc[a]
        out_3[3, k, a] = fh[a]
        for b in range(3):
            rot[k, a, b] = Re[a, b]
    f_n[k] = fn


# The step loop holds no reference counts (``_nrt=False``: it allocates nothing and
# creates no array views; run_nlink_kernel owns the work arrays).
@njit(_nrt=False, **JIT_OPTIONS)  # type: ignore[call-overload]  # numba's private flag
def _steps(ch, n, fl, jp, g33, gn, ep, xr, xdr, Ks, Ds, Rr, hp, hv, dt, ca, cb, out_n, out_3,
           rot, f_n, y, R, o, z, xe, Re, I6, h, gq, w, G, J, Af, piv, Bm, W6, u, qb, qn, IA,
           pA, cA, UA, du, wv, P, Y, S, s0, c0, sq, cq, q0, q, qd, th, thd, xd, fc, fh, ks,
           yi, tau, tau_m, held, qdd):  # pragma: no cover - compiled
    """The step loop of :func:`run_nlink_kernel` (its work arrays as arguments)."""
    N = xr.shape[0]
    ny = 4 * n
    ratio = fl[2]
    for k in range(N):
        # sin/cos of the step's link angles: directly every 64 steps, else by angle addition
        # from the previous step's (error < 2e-15 per step, so < 1.3e-13 between resets)
        if k % 64 == 0:
            for i in range(n):
                s0[i], c0[i] = np.sin(y[i]), np.cos(y[i])
        else:
            shifted_sin_cos(n, s0, c0, q0, y, sq, cq)
            for i in range(n):
                s0[i], c0[i] = sq[i], cq[i]
        for i in range(n):
            q0[i] = y[i]
        if fl[1] == 1 and k % ratio == 0:
            for i in range(n):
                th[i], thd[i] = y[2 * n + i], y[3 * n + i]
                tau[i] = jp[0, i] * (y[2 * n + i] - y[i]) + jp[1, i] * (y[3 * n + i] - y[n + i])
            _control(ch, n, fl, jp, g33, gn, k, 0.0, th, thd, q0, s0, c0, sq, cq, tau, xr, xdr,
                     Ks, Ds, Rr, held, R, o, z, xe, Re, I6, gq, w, G, J, Af, piv, Bm, W6, u, qb,
                     qn, wv, P, Y, S)
        for st in range(6):
            _stage_state(n, st, y, dt, ca, ks, yi, jp, q, qd, th, thd, tau)
            c = cb[1, st]
            if fl[1] == 1:
                for i in range(n):
                    tau_m[i] = held[i]
            else:
                _control(ch, n, fl, jp, g33, gn, k, c, th, thd, q0, s0, c0, sq, cq, tau, xr, xdr,
                         Ks, Ds, Rr, tau_m, R, o, z, xe, Re, I6, gq, w, G, J, Af, piv, Bm, W6, u,
                         qb, qn, wv, P, Y, S)
            # the plant (4.1)-(4.5): qdd = M^{-1} (tau + J^T f - C qd - g) by the
            # articulated-body algorithm
            _stage_kinematics(ch, n, s0, c0, q0, q, qd, sq, cq, R, o, z, xe, Re, I6, J, xd)
            fn = _external_force(fl, g33, ep, hp, hv, k, c, xe, xd, S, fc, fh)
            f0, f1, f2 = fc[0] + fh[0], fc[1] + fh[1], fc[2] + fh[2]
            for i in range(n):
                h[i] = tau[i] + (J[0, i] * f0 + J[1, i] * f1 + J[2, i] * f2)
            _aba_inline(ch, n, o, z, I6, qd, h, qdd, IA, pA, cA, UA, du)
            _derivative_row(n, fl, jp, st, qd, qdd, thd, tau, tau_m, ks)
            if st == 0:
                _record(n, k, q, qd, th, thd, tau, tau_m, xe, xd, fc, fh, Re, fn, out_n, out_3,
                        rot, f_n)
                if k == N - 1:
                    return -1
        ok = True
        for j in range(ny):
            yi[j] = 0.0
        for m in range(6):
            b_m = cb[0, m]
            for j in range(ny):
                yi[j] += b_m * ks[m, j]
        for j in range(ny):
            y[j] = y[j] + dt * yi[j]
            if not np.isfinite(y[j]):
                ok = False
        if not ok:
            return k + 1
    return -1
