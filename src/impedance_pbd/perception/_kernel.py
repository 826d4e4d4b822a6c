"""Compiled per-sample kernel of the recursive estimator (docs/theory.md §2.11).

One call processes a run of samples and is used both by the streaming
``RecursiveEstimator.step`` (one sample) and by ``RecursiveEstimator.run``
(whole arrays or chunks), so the two give bit-identical results.  The plain
numpy oracle is :mod:`impedance_pbd.perception._oracle`.

Per sample ``k`` (``d`` identified components, ``n = 1 + 3d``):

1. virtual soft finger (3.6)-(3.7), Tustin;
2. ``phi_k`` (3.14) and ``psi_I,k = T^T psi_k`` (docs/theory.md §2.3);
3. speed-dependent forgetting ``du_k``, ``r_k = 2^-du_k`` (3.31)-(3.32);
4. ``R, Q, F`` recursions (3.33)-(3.35) (in the ``psi_I`` parametrisation,
   so ``R`` here is the thesis's ``T^T R T``);
5. ``Theta_I = R^{-1} Q`` (3.23) and ``S = F - Q^T R^{-1} Q`` (3.25) by a
   Cholesky factorisation of the unit-diagonal equilibrated ``R`` with a pivot
   floor (``rcond``) and optional Levenberg-Marquardt damping -- no inverse
   of ``R`` is formed;
6. uncertainty ``sigma_rb = sqrt(A S_bb [R^{-1}]_rr)`` (3.29, docs/theory.md §2.5);
7. referential instant kappa (3.36) by a monotone pointer into a ring buffer
   of the models of the last ``W`` samples, and the mismatch ``e`` (3.41)
   with that stored model;
8. detection (model mismatch or force threshold), reset of ``R, Q, F``.

Each step is a small function inlined (``inline="always"``) into the loop
:func:`_samples`; the configuration crosses in one record of the
structured dtype :data:`CONFIG`, the scalar state in one record of the structured dtype
:data:`STATE` (read and written by field name, ``st.ucum``), the last two
samples in the named tuple :data:`History`, and the rest in three more named
tuples (:data:`Ring`, :data:`Outputs`, :data:`_Work`).  The loop is compiled
without reference counting (it allocates nothing), so the split costs no
per-sample ``incref``/``decref`` of the arrays the steps take.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from impedance_pbd.perception._vsf import vsf_coefficients

# --- the estimator's configuration: one record, its fields named once -----------
CONFIG = np.dtype([
    # virtual soft finger K_v (N/m), B_v (N s/m) (3.6); forgetting half-lives X_H (m),
    # T_H (s) (3.32); confidence A (3.28); referential distance U (3.36); sample time (s)
    ("kv", np.float64), ("bv", np.float64), ("xh", np.float64), ("th", np.float64),
    ("a", np.float64), ("u", np.float64), ("ts", np.float64),
    # threshold detector: force threshold (N), fixed noise floor (N; < 0: estimated),
    # its sigmas and warm-up samples, least floor (N)
    ("fth", np.float64), ("floor", np.float64), ("nsig", np.float64), ("warm", np.float64),
    ("fmin", np.float64),
    # reset eps (3.40), residual floors (absolute N^2, relative), damped least squares,
    # rcond, post-reset margin, detector (DET_*), kappa ring length W (samples)
    ("eps", np.float64), ("sfloor", np.float64), ("srel", np.float64), ("damp", np.float64),
    ("rcond", np.float64), ("margin", np.float64), ("det", np.float64), ("w", np.float64),
])

# --- the estimator's scalar state: one record, its fields named once ------------
STATE = np.dtype([
    # sample counter k; first sample after the last reset, i0 (the ring holds
    # models from there on); start of the current run of e > 1; kappa pointer
    ("k", np.int64), ("i0", np.int64), ("krun", np.int64), ("kp", np.int64),
    # threshold detector: in contact, last sample at the noise floor, release pending
    # (its detection sample, the sample of the least force since), last boundary
    ("contact", np.int64), ("lastfloor", np.int64), ("pending", np.int64),
    ("pend_det", np.int64), ("pendmin", np.int64), ("lastb", np.int64),
    # path u_k (3.31) now and at the last reset
    ("ucum", np.float64), ("ureset", np.float64),
    # Welford statistics of the free-phase force norm: count, mean, sum of squares, N
    ("fcount", np.float64), ("fmean", np.float64), ("fm2", np.float64),
    # times, s, of: last floor sample, pending release, its least force (N) and time,
    # last boundary, previous sample, first sample
    ("lastfloor_t", np.float64), ("pend_t", np.float64), ("pendmin_v", np.float64),
    ("pendmin_t", np.float64), ("lastb_t", np.float64), ("tprev", np.float64),
    ("t0", np.float64),
])


def pack_config(**fields: float) -> np.ndarray:
    """The estimator's configuration, a one-element array of :data:`CONFIG`.

    Parameters
    ----------
    **fields : float
        Every field of :data:`CONFIG`, by name (units as commented there).

    Returns
    -------
    ndarray, shape (1,), dtype CONFIG

    Raises
    ------
    KeyError
        When a field is missing or unknown (a programming error: a silent zero
        would be a wrong configuration).
    """
    names = set(CONFIG.names or ())
    if set(fields) != names:
        raise KeyError(f"CONFIG fields: missing {sorted(names - set(fields))}, "
                       f"unknown {sorted(set(fields) - names)}")
    cfg = np.zeros(1, dtype=CONFIG)
    for name, value in fields.items():
        cfg[name] = value
    return cfg


def initial_state() -> np.ndarray:
    """The state before the first sample, a one-element array of :data:`STATE`."""
    st = np.zeros(1, dtype=STATE)
    st["i0"] = 2
    st["kp"] = 2
    st["krun"] = -1
    st["lastfloor"] = -1
    st["lastb"] = -1
    return st


# The last two samples (forces and VSF positions, ``d`` each) and the VSF
# displacement ``dp_v`` (3.6)-(3.7) that the next sample continues from.
History = namedtuple("History", "dpv f1 f2 p1 p2")


def initial_history(d: int) -> History:
    """Zero :data:`History` for ``d`` identified components."""
    return History(np.zeros(d), np.zeros(d), np.zeros(d), np.zeros(d), np.zeros(d))

# --- event kinds ---------------------------------------------------------------
EV_MODEL, EV_GAIN, EV_LOSS = 0, 1, 2

DET_MODEL, DET_THRESHOLD = 0, 1

_LN2 = math.log(2.0)


@njit(cache=True, inline="always")
def reset_rls(R, Q, F, eps):
    """``R = eps I``, ``Q = 0``, ``F = eps I`` (docs/theory.md §2.7, §8.7)."""
    n = R.shape[0]
    d = F.shape[0]
    for i in range(n):
        for j in range(n):
            R[i, j] = 0.0
        R[i, i] = eps
        for b in range(d):
            Q[i, b] = 0.0
    for i in range(d):
        for j in range(d):
            F[i, j] = 0.0
        F[i, i] = eps


# inlined: called with the event kinds as constants, each would compile a Literal[int]
# specialisation of its own
@njit(cache=True, inline="always")
def _emit(ev, n_ev, kind, onset, det, onset_t, det_t):
    ev[n_ev, 0] = onset
    ev[n_ev, 1] = det
    ev[n_ev, 2] = onset_t
    ev[n_ev, 3] = det_t
    ev[n_ev, 4] = kind
    return n_ev + 1


# --- step 1: virtual soft finger ------------------------------------------------
@njit(cache=True, inline="always")
def _soft_finger(pos, frc, i, axes, k, K_v, va, vb, hist, f, p):
    """Read ``f_k`` and form the virtual position ``p_k = x_k + dp_v,k`` (3.6)-(3.7), Tustin.

    The first sample starts at static equilibrium, ``dp_v = f / K_v``.
    """
    d = axes.shape[0]
    for j in range(d):
        f[j] = frc[i, axes[j]]
    if k == 0:
        for j in range(d):
            hist.dpv[j] = f[j] / K_v
    else:
        for j in range(d):
            hist.dpv[j] = (f[j] + hist.f1[j] + va * hist.dpv[j]) / vb
    for j in range(d):
        p[j] = pos[i, axes[j]] + hist.dpv[j]


@njit(cache=True, inline="always")
def _shift_history(hist, f, p):
    """``f_{k-2} <- f_{k-1} <- f_k`` and the same for ``p``."""
    for j in range(f.shape[0]):
        hist.f2[j] = hist.f1[j]
        hist.f1[j] = f[j]
        hist.p2[j] = hist.p1[j]
        hist.p1[j] = p[j]


# --- step 3: speed-dependent forgetting -------------------------------------------
@njit(cache=True, inline="always")
def _forgetting_step(p, hist, ts, inv_xh, du_max):
    """Path increment ``du_k = min(|p_k - p_{k-1}| / x_h, T_s / t_h)`` (3.31) and speed, m/s."""
    dist2 = 0.0
    for j in range(p.shape[0]):
        dd = p[j] - hist.p1[j]
        dist2 += dd * dd
    dist = math.sqrt(dist2)
    du = dist * inv_xh
    if du > du_max:
        du = du_max
    return du, dist / ts


# --- steps 2 and 4: regression data and recursive sums ----------------------------
@njit(cache=True, inline="always")
def _regression_data(f, p, hist, c2, c4, phi, psi):
    """``phi_k`` (3.14) and ``psi_I,k = T^T psi_k`` (docs/theory.md §2.3)."""
    d = f.shape[0]
    psi[0] = 4.0
    for j in range(d):
        phi[j] = f[j] + 2.0 * hist.f1[j] + hist.f2[j]
        psi[1 + j] = p[j] + 2.0 * hist.p1[j] + hist.p2[j]
        psi[1 + d + j] = c2 * (p[j] - hist.p2[j])
        psi[1 + 2 * d + j] = c4 * (p[j] - 2.0 * hist.p1[j] + hist.p2[j])


@njit(cache=True, inline="always")
def _rls_update(R, Q, F, psi, phi, r):
    """``X <- r X + (1 - r) a b^T`` for ``R, Q, F`` (3.33)-(3.35); lower triangles of R and F."""
    n = psi.shape[0]
    d = phi.shape[0]
    w = 1.0 - r
    for a in range(n):
        wa = w * psi[a]
        for b in range(a + 1):
            R[a, b] = r * R[a, b] + wa * psi[b]
        for b in range(d):
            Q[a, b] = r * Q[a, b] + wa * phi[b]
    for a in range(d):
        wa = w * phi[a]
        for b in range(a + 1):
            F[a, b] = r * F[a, b] + wa * phi[b]


# --- step 5: factorisations and the least-squares solution ------------------------
@njit(cache=True, inline="always")
def _cholesky_floor(M, scale, add, floor, L):
    """Lower Cholesky factor ``L`` of ``D M D + add I`` (``D = diag(scale)``, lower triangle of M).

    A pivot that is not above ``floor`` is set to ``floor`` (docs/theory.md §2.11),
    which keeps the factor regular for a rank-deficient ``M``.
    """
    n = M.shape[0]
    for jj in range(n):
        s = M[jj, jj] * scale[jj] * scale[jj] + add
        for kk in range(jj):
            s -= L[jj, kk] * L[jj, kk]
        if not (s > floor):
            s = floor
        ljj = math.sqrt(s)
        L[jj, jj] = ljj
        for ii in range(jj + 1, n):
            s = M[ii, jj] * scale[ii] * scale[jj]
            for kk in range(jj):
                s -= L[ii, kk] * L[jj, kk]
            L[ii, jj] = s / ljj


@njit(cache=True, inline="always")
def _lower_inverse(L, Linv):
    """Inverse of the lower-triangular ``L`` (lower triangle of ``Linv``)."""
    n = L.shape[0]
    for jj in range(n):
        Linv[jj, jj] = 1.0 / L[jj, jj]
        for ii in range(jj + 1, n):
            s = 0.0
            for kk in range(jj, ii):
                s += L[ii, kk] * Linv[kk, jj]
            Linv[ii, jj] = -s / L[ii, ii]


@njit(cache=True, inline="always")
def _equilibrate(R, Dsc):
    """Unit-diagonal scaling ``D = diag(R)^{-1/2}`` (1 where a diagonal entry is not positive)."""
    for a in range(R.shape[0]):
        raa = R[a, a]
        Dsc[a] = 1.0 / math.sqrt(raa) if raa > 1e-300 else 1.0


@njit(cache=True, inline="always")
def _solve_theta(L, Dsc, Q, Y, Z, theta):
    """``Theta_I = R^{-1} Q`` (3.23) from ``L L^T = D R D``.

    Forward ``L Y = D Q``, back ``L^T Z = Y``, then ``Theta_I = D Z``.
    """
    n, d = Q.shape
    for a in range(n):
        for b in range(d):
            s = Dsc[a] * Q[a, b]
            for kk in range(a):
                s -= L[a, kk] * Y[kk, b]
            Y[a, b] = s / L[a, a]
    for a in range(n - 1, -1, -1):
        for b in range(d):
            s = Y[a, b]
            for kk in range(a + 1, n):
                s -= L[kk, a] * Z[kk, b]
            Z[a, b] = s / L[a, a]
    for a in range(n):
        for b in range(d):
            theta[a, b] = Dsc[a] * Z[a, b]


@njit(cache=True, inline="always")
def _residual(F, Y, S, sfloor0, srel):
    """``S = F - Q^T R^{-1} Q = F - Y^T Y`` (3.25); returns the pivot floor of ``S``.

    The floor is absolute plus relative to the weighted force power ``tr(F)/d``.
    """
    n, d = Y.shape
    for a in range(d):
        for b in range(a + 1):
            s = F[a, b]
            for kk in range(n):
                s -= Y[kk, a] * Y[kk, b]
            S[a, b] = s
            S[b, a] = s
    trF = 0.0
    for jj in range(d):
        trF += F[jj, jj]
    return sfloor0 + srel * trF / d


@njit(cache=True, inline="always")
def _gram_factor(Linv, Dsc, G, dR):
    """``G = L^{-1} D``, so ``psi^T R^{-1} psi = |G psi|^2`` and ``[R^{-1}]_rr = sum_i G_ir^2``."""
    n = Linv.shape[0]
    for a in range(n):
        for b in range(a + 1):
            G[a, b] = Linv[a, b] * Dsc[b]
    for b in range(n):
        s = 0.0
        for a in range(b, n):
            s += G[a, b] * G[a, b]
        dR[b] = s


# --- step 6: uncertainty and the output check --------------------------------------
@njit(cache=True, inline="always")
def _uncertainty(S, sfloor, A, dR, sigma):
    """``sigma_rb = sqrt(A S_bb [R^{-1}]_rr)`` (3.29, docs/theory.md §2.5)."""
    n, d = sigma.shape
    for b in range(d):
        sbb = S[b, b]
        if sbb < 0.0:
            sbb = 0.0
        sbb += sfloor
        for a in range(n):
            sigma[a, b] = math.sqrt(A * sbb * dR[a])


@njit(cache=True, inline="always")
def _predict(theta, psi, phihat):
    """Output check ``phi_hat = Theta_I^T psi_I`` (2.9)."""
    n, d = theta.shape
    for b in range(d):
        s = 0.0
        for a in range(n):
            s += theta[a, b] * psi[a]
        phihat[b] = s


@njit(cache=True, inline="always")
def _clear_estimate(theta, sigma, phi, phihat):
    """No estimate before the third sample: NaN."""
    n, d = theta.shape
    for a in range(n):
        for b in range(d):
            theta[a, b] = np.nan
            sigma[a, b] = np.nan
    for b in range(d):
        phi[b] = np.nan
        phihat[b] = np.nan


# --- step 7: referential instant and mismatch ---------------------------------------
@njit(cache=True, inline="always")
def _referential_instant(st, k, W, ucum, ring_u, U):
    """Latest stored ``kappa < k`` with ``u_k - u_kappa >= U`` (3.36), or -1.

    A monotone pointer ``st.kp`` into the ring of the last ``W`` models.
    """
    kappa = -1
    lo = k - W
    if lo < st.i0:
        lo = st.i0
    if k - 1 >= lo:
        kp = st.kp
        if kp < lo:
            kp = lo
        if ucum - ring_u[kp % W] >= U:
            while kp + 1 <= k - 1 and ucum - ring_u[(kp + 1) % W] >= U:
                kp += 1
            kappa = kp
        st.kp = kp
    return kappa


@njit(cache=True, inline="always")
def _mismatch(slot, phi, psi, ring, res, A):
    """Mismatch with the model stored at ``kappa`` (3.41).

    ``e = |L_S^{-1} (phi - Theta_kappa^T psi)|^2 / (A |G_kappa psi|^2)``.
    """
    n = psi.shape[0]
    d = phi.shape[0]
    for b in range(d):
        s = phi[b]
        for a in range(n):
            s -= ring.theta[slot, a, b] * psi[a]
        res[b] = s
    return _lower_norm2(ring.ls, slot, res) / (A * _lower_norm2(ring.g, slot, psi))


@njit(cache=True, inline="always")
def _lower_norm2(M, slot, x):
    """``|L x|^2`` for the lower-triangular ``L = M[slot]``."""
    out = 0.0
    for a in range(x.shape[0]):
        s = 0.0
        for b in range(a + 1):
            s += M[slot, a, b] * x[b]
        out += s * s
    return out


@njit(cache=True, inline="always")
def _store_model(ring, slot, ucum, tk, theta, G, Lsinv):
    """Keep the model of this sample (path, time, ``Theta``, ``G``, ``L_S^{-1}``) in the ring."""
    n, d = theta.shape
    ring.u[slot] = ucum
    ring.t[slot] = tk
    for a in range(n):
        for b in range(d):
            ring.theta[slot, a, b] = theta[a, b]
        for b in range(a + 1):
            ring.g[slot, a, b] = G[a, b]
    for a in range(d):
        for b in range(a + 1):
            ring.ls[slot, a, b] = Lsinv[a, b]


# --- step 8': Method 1, force-norm threshold -----------------------------------------
@njit(cache=True, inline="always")
def _norm(f):
    s = 0.0
    for j in range(f.shape[0]):
        s += f[j] * f[j]
    return math.sqrt(s)


@njit(cache=True, inline="always")
def _noise_level(st, floor_fixed, nsig, level_min, thr):
    """No-contact force level, N: fixed, or mean + ``nsig`` std of the free phase.

    Clipped to ``[level_min, thr]``.
    """
    if floor_fixed >= 0.0:
        level = floor_fixed
    elif st.fcount >= 1.0:
        level = st.fmean + nsig * math.sqrt(st.fm2 / st.fcount)
    else:
        level = 0.0
    # a no-contact level of exactly 0 (noise-free data) would place a
    # release at the end of any filter tail: keep the physical minimum
    if level < level_min:
        level = level_min
    if level > thr:
        level = thr
    return level


@njit(cache=True, inline="always")
def _free_phase(st, nf, level, k, tk, floor_fixed, warm):
    """Below the threshold out of contact: last floor instant and Welford noise statistics."""
    if nf <= level:
        st.lastfloor = k
        st.lastfloor_t = tk
    if floor_fixed < 0.0 and st.pending == 0 and (st.fcount < warm or nf <= level):
        st.fcount += 1.0
        delta = nf - st.fmean
        st.fmean += delta / st.fcount
        st.fm2 += delta * (nf - st.fmean)


@njit(cache=True, inline="always")
def _threshold_events(st, nf, k, tk, thr, level, floor_fixed, warm, ev, n_ev):
    """Contact gain and loss by ``|f| > thr``, boundaries at the noise floor.

    Returns ``(n_ev, reset)``: the event count and whether ``R, Q, F`` are reset.
    """
    detected = False
    if k == 0:
        st.contact = 1 if nf > thr else 0
    elif st.contact == 1 and not (nf > thr):
        # contact lost: reset now, boundary when the force is back at the floor
        st.contact = 0
        st.pending = 1
        st.pend_det = k
        st.pend_t = tk
        st.pendmin_v = nf
        st.pendmin = k
        st.pendmin_t = tk
        detected = True
    if st.contact == 0:
        if st.pending == 1:
            if nf <= level:
                # release confirmed now (onset k-1, the last sample above the
                # no-contact level; detection k, always after the onset); the
                # estimator is reset again so that no contact fit carries
                # over into the free motion
                n_ev = _emit(ev, n_ev, EV_LOSS, k - 1, k, st.tprev, tk)
                st.pending = 0
                st.lastb = k - 1
                st.lastb_t = st.tprev
                detected = True
            elif nf < st.pendmin_v:
                st.pendmin_v = nf
                st.pendmin = k
                st.pendmin_t = tk
        if nf > thr and k > 0:
            if st.pending == 1:
                # back above the threshold before the force returned to the
                # no-contact level: contact was never lost (threshold chatter);
                # reset as the thesis does, but report no discontinuity
                st.pending = 0
            else:
                onset = st.lastfloor
                onset_t = st.lastfloor_t
                if st.lastb > onset:
                    onset = st.lastb
                    onset_t = st.lastb_t
                if onset < 0:
                    onset = 0
                    onset_t = st.t0
                n_ev = _emit(ev, n_ev, EV_GAIN, onset, k, onset_t, tk)
            st.contact = 1
            detected = True
        elif not (nf > thr):
            _free_phase(st, nf, level, k, tk, floor_fixed, warm)
    return n_ev, detected


# Models of the last ``W`` samples (step 7): path ``u``, time, ``Theta``, ``G``, ``L_S^{-1}``.
Ring = namedtuple("Ring", "u t theta g ls")
# Per-sample output arrays (rows ``o_start..``), the fields of ``RecursiveResult``.
Outputs = namedtuple("Outputs", "k t theta sigma e du speed phi phihat kappa contact pos")
# Scratch of one sample: vectors, factors and the current estimate (``d`` axes, ``n = 1 + 3d``).
_Work = namedtuple(
    "_Work", "p f phi psi Dsc ones L Linv G Y Z theta sigma S Ls Lsinv dR res phihat"
)


@njit(cache=True, inline="always")
def _work(d):  # pragma: no cover - compiled
    n = 1 + 3 * d
    return _Work(
        np.empty(d), np.empty(d), np.empty(d), np.empty(n), np.empty(n), np.ones(d),
        np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.empty((n, d)), np.empty((n, d)),
        np.full((n, d), np.nan), np.full((n, d), np.nan),
        np.empty((d, d)), np.zeros((d, d)), np.zeros((d, d)), np.empty(n), np.empty(d),
        np.full(d, np.nan),
    )


@njit(cache=True, inline="always")
def _write_row(out, o, k, tk, theta, sigma, e, du, speed, phi, phihat, p, kappa, contact):
    """Row ``o`` of the outputs (``phi`` is NaN before the third sample)."""
    n, d = theta.shape
    out.k[o] = k
    out.t[o] = tk
    for a in range(n):
        for b in range(d):
            out.theta[o, a, b] = theta[a, b]
            out.sigma[o, a, b] = sigma[a, b]
    out.e[o] = e
    out.du[o] = du
    out.speed[o] = speed
    for b in range(d):
        out.phi[o, b] = phi[b] if k >= 2 else np.nan
        out.phihat[o, b] = phihat[b]
        out.pos[o, b] = p[b]
    out.kappa[o] = kappa
    out.contact[o] = contact


@njit(cache=True)
def run_estimator(
    t, pos, frc, axes, i_start, i_end, dec, cfg, state, hist, R, Q, F, ring, out, o_start,
    ev, ev_cap,
):  # pragma: no cover - compiled; tested against the reference
    """Process samples ``i_start..i_end-1`` of the arrays; returns (i_next, o_next, n_events).

    ``cfg`` is the one-element :data:`CONFIG` array, ``state`` the one-element
    :data:`STATE` array (:func:`initial_state`), ``hist`` the :data:`History`
    (:func:`initial_history`), ``ring`` the :data:`Ring` of the last ``W``
    models and ``out`` the :data:`Outputs` rows from ``o_start`` on, all
    updated in place.  ``pos`` and ``frc`` are the full (n, 3) base-frame
    arrays; ``axes`` selects the identified components.  Stops early (after a
    sample) when the event buffer is nearly full.  Allocates the scratch and
    runs :func:`_samples`.
    """
    return _samples(t, pos, frc, axes, i_start, i_end, dec, cfg[0], state[0], hist, R, Q, F,
                    ring, out, o_start, ev, ev_cap, _work(axes.shape[0]))


# The loop holds no reference counts (``_nrt=False``: it allocates nothing; the
# arrays are owned by ``run_estimator`` and the caller); the steps are inlined into it
# at the numba-IR level, so the compiled loop is that of one hand-written function.
@njit(cache=True, _nrt=False)  # type: ignore[call-overload]  # numba's private flag
def _samples(t, pos, frc, axes, i_start, i_end, dec, cfg, st, hist, R, Q, F,
             ring, out, o_start, ev, ev_cap, w):  # pragma: no cover - compiled
    """The per-sample loop of :func:`run_estimator`, steps numbered as in the module docstring."""
    K_v = cfg.kv
    ts = cfg.ts
    va, vb = vsf_coefficients(K_v, cfg.bv, ts)
    du_max = ts / cfg.th
    inv_xh = 1.0 / cfg.xh
    A = cfg.a
    detector = int(cfg.det)
    W = int(cfg.w)
    c2 = 2.0 / ts
    c4 = 4.0 / (ts * ts)
    damp = cfg.damp
    rcond = cfg.rcond
    sfloor0 = cfg.sfloor
    srel = cfg.srel
    U = cfg.u
    margin = cfg.margin
    thr = cfg.fth
    floor_fixed = cfg.floor
    nsig = cfg.nsig
    level_min = cfg.fmin
    warm = cfg.warm
    eps = cfg.eps
    p, f, phi, psi, Dsc, ones, L, Linv, G = w.p, w.f, w.phi, w.psi, w.Dsc, w.ones, w.L, w.Linv, w.G
    Y, Z, theta, sigma, S, Ls, Lsinv = w.Y, w.Z, w.theta, w.sigma, w.S, w.Ls, w.Lsinv
    dR, res, phihat = w.dR, w.res, w.phihat
    o = o_start
    n_ev = 0
    i = i_start
    while i < i_end:
        k = st.k
        tk = t[i]
        _soft_finger(pos, frc, i, axes, k, K_v, va, vb, hist, f, p)  # 1.
        du = np.nan
        speed = np.nan
        if k >= 1:  # 3.
            du, speed = _forgetting_step(p, hist, ts, inv_xh, du_max)
            st.ucum += du
        ucum = st.ucum
        e = np.nan
        kappa = -1
        detected = False
        if k >= 2:
            _regression_data(f, p, hist, c2, c4, phi, psi)  # 2.
            _rls_update(R, Q, F, psi, phi, math.exp(-du * _LN2))  # 4. r_k = 2^(-du_k) (3.32)
            _equilibrate(R, Dsc)  # 5.
            _cholesky_floor(R, Dsc, damp, rcond, L)
            _solve_theta(L, Dsc, Q, Y, Z, theta)
            sfloor = _residual(F, Y, S, sfloor0, srel)
            _cholesky_floor(S, ones, sfloor, sfloor, Ls)  # S + floor I, positive definite
            _lower_inverse(Ls, Lsinv)
            _lower_inverse(L, Linv)
            _gram_factor(Linv, Dsc, G, dR)
            _uncertainty(S, sfloor, A, dR, sigma)  # 6.
            _predict(theta, psi, phihat)
            kappa = _referential_instant(st, k, W, ucum, ring.u, U)  # 7.
            if kappa >= 0 and ring.u[kappa % W] - st.ureset >= margin:
                e = _mismatch(kappa % W, phi, psi, ring, res, A)
            else:
                kappa = -1
            if detector == DET_MODEL:  # 8.
                if e > 1.0:  # False for NaN
                    if st.krun < 0:
                        st.krun = k
                    if st.krun <= kappa + 1:
                        # e > 1 at every instant kappa+1..k: discontinuity at kappa
                        n_ev = _emit(ev, n_ev, EV_MODEL, kappa, k, ring.t[kappa % W], tk)
                        detected = True
                else:
                    st.krun = -1
        else:
            _clear_estimate(theta, sigma, phi, phihat)
        # 8'. Method 1: force-norm threshold, boundaries at the noise floor
        nf = _norm(f)
        if k == 0:
            st.t0 = tk
        if detector == DET_MODEL:
            st.contact = 1 if nf > thr else 0
        else:
            level = _noise_level(st, floor_fixed, nsig, level_min, thr)
            n_ev, lost_or_gained = _threshold_events(
                st, nf, k, tk, thr, level, floor_fixed, warm, ev, n_ev)
            detected = detected or lost_or_gained
        # reset of R, Q, F on a discontinuity (docs/theory.md §2.7 step 5)
        if detected:
            reset_rls(R, Q, F, eps)
            st.i0 = k + 1
            st.kp = k + 1
            st.krun = -1
            st.ureset = ucum
        elif k >= 2 and k >= st.i0:
            _store_model(ring, k % W, ucum, tk, theta, G, Lsinv)
        # per-sample outputs (decimated)
        if k % dec == 0:  # per-sample outputs (decimated)
            _write_row(out, o, k, tk, theta, sigma, e, du, speed, phi, phihat, p, kappa,
                       st.contact)
            o += 1
        _shift_history(hist, f, p)
        st.tprev = tk
        st.k = k + 1
        i += 1
        if n_ev + 3 > ev_cap:
            break
    return i, o, n_ev
