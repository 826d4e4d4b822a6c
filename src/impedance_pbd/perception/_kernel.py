"""Compiled per-sample kernel of the recursive estimator (docs/theory.md §2.11).

One call processes a run of samples and is used both by the streaming
``RecursiveEstimator.step`` (one sample) and by ``RecursiveEstimator.run``
(whole arrays or chunks), so the two give bit-identical results.  The plain
numpy oracle is :mod:`impedance_pbd.perception._reference`.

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
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from impedance_pbd.perception._vsf import vsf_coefficients

# --- indices into the configuration vector -----------------------------------
C_KV, C_BV, C_XH, C_TH, C_A, C_U, C_TS = 0, 1, 2, 3, 4, 5, 6
C_FTH, C_FLOOR, C_NSIG, C_WARM = 7, 8, 9, 10
C_EPS, C_SFLOOR, C_DAMP, C_RCOND, C_MARGIN, C_DET, C_W = 11, 12, 13, 14, 15, 16, 17
C_SREL, C_FMIN = 18, 19
N_CFG = 20

# --- float state ---------------------------------------------------------------
S_UCUM, S_URESET, S_FCOUNT, S_FMEAN, S_FM2 = 0, 1, 2, 3, 4
S_LASTFLOOR_T, S_PEND_T, S_PENDMIN_V, S_PENDMIN_T, S_LASTB_T, S_TPREV, S_T0 = 5, 6, 7, 8, 9, 10, 11
N_FS = 12

# --- integer state -------------------------------------------------------------
I_K, I_I0, I_KRUN, I_KP, I_CONTACT, I_LASTFLOOR = 0, 1, 2, 3, 4, 5
I_PENDING, I_PEND_DET, I_PENDMIN, I_LASTB = 6, 7, 8, 9
N_IS = 10

# --- history rows: dp_v, f_{k-1}, f_{k-2}, p_{k-1}, p_{k-2} --------------------
H_DPV, H_F1, H_F2, H_P1, H_P2 = 0, 1, 2, 3, 4

# --- event kinds ---------------------------------------------------------------
EV_MODEL, EV_GAIN, EV_LOSS = 0, 1, 2

DET_MODEL, DET_THRESHOLD = 0, 1

_LN2 = math.log(2.0)


@njit(cache=True)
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


@njit(cache=True)
def process(
    t, pos, frc, axes, i_start, i_end, dec,
    cfg, fs, ist, hist, R, Q, F,
    ring_u, ring_t, ring_theta, ring_g, ring_ls,
    out_k, out_t, out_theta, out_sigma, out_e, out_du, out_speed,
    out_phi, out_phihat, out_kappa, out_contact, out_pos, o_start,
    ev, ev_cap,
):  # pragma: no cover - compiled; tested against the reference
    """Process samples ``i_start..i_end-1`` of the arrays; returns (i_next, o_next, n_events).

    ``pos`` and ``frc`` are the full (n, 3) base-frame arrays; ``axes`` selects
    the identified components.  Stops early (after a sample) when the event
    buffer is nearly full.
    """
    d = axes.shape[0]
    n = 1 + 3 * d
    K_v = cfg[C_KV]
    ts = cfg[C_TS]
    va, vb = vsf_coefficients(K_v, cfg[C_BV], ts)
    du_max = ts / cfg[C_TH]
    inv_xh = 1.0 / cfg[C_XH]
    A = cfg[C_A]
    U = cfg[C_U]
    thr = cfg[C_FTH]
    floor_fixed = cfg[C_FLOOR]
    nsig = cfg[C_NSIG]
    warm = cfg[C_WARM]
    eps = cfg[C_EPS]
    sfloor0 = cfg[C_SFLOOR]
    srel = cfg[C_SREL]
    damp = cfg[C_DAMP]
    rcond = cfg[C_RCOND]
    margin = cfg[C_MARGIN]
    detector = int(cfg[C_DET])
    W = int(cfg[C_W])
    level_min = cfg[C_FMIN]
    c2 = 2.0 / ts
    c4 = 4.0 / (ts * ts)

    p = np.empty(d)
    f = np.empty(d)
    phi = np.empty(d)
    psi = np.empty(n)
    Dsc = np.empty(n)
    L = np.zeros((n, n))
    Linv = np.zeros((n, n))
    G = np.zeros((n, n))
    Y = np.empty((n, d))
    Z = np.empty((n, d))
    theta = np.full((n, d), np.nan)
    sigma = np.full((n, d), np.nan)
    S = np.empty((d, d))
    Ls = np.zeros((d, d))
    Lsinv = np.zeros((d, d))
    dR = np.empty(n)
    res = np.empty(d)
    phihat = np.full(d, np.nan)

    o = o_start
    n_ev = 0
    i = i_start
    while i < i_end:
        k = ist[I_K]
        tk = t[i]
        for j in range(d):
            f[j] = frc[i, axes[j]]
        # 1. virtual soft finger (3.6)-(3.7), Tustin (start at static equilibrium)
        if k == 0:
            for j in range(d):
                hist[H_DPV, j] = f[j] / K_v
        else:
            for j in range(d):
                hist[H_DPV, j] = (f[j] + hist[H_F1, j] + va * hist[H_DPV, j]) / vb
        for j in range(d):
            p[j] = pos[i, axes[j]] + hist[H_DPV, j]
        # 3. speed-dependent forgetting (3.31)-(3.32)
        du = np.nan
        speed = np.nan
        if k >= 1:
            dist2 = 0.0
            for j in range(d):
                dd = p[j] - hist[H_P1, j]
                dist2 += dd * dd
            dist = math.sqrt(dist2)
            speed = dist / ts
            du = dist * inv_xh
            if du > du_max:
                du = du_max
            fs[S_UCUM] += du
        ucum = fs[S_UCUM]
        e = np.nan
        kappa = -1
        detected = False
        if k >= 2:
            r = math.exp(-du * _LN2)  # r_k = 2^(-du_k)
            w = 1.0 - r
            # 2. regression data (3.14) and psi_I = T^T psi (docs/theory.md §2.3)
            psi[0] = 4.0
            for j in range(d):
                phi[j] = f[j] + 2.0 * hist[H_F1, j] + hist[H_F2, j]
                psi[1 + j] = p[j] + 2.0 * hist[H_P1, j] + hist[H_P2, j]
                psi[1 + d + j] = c2 * (p[j] - hist[H_P2, j])
                psi[1 + 2 * d + j] = c4 * (p[j] - 2.0 * hist[H_P1, j] + hist[H_P2, j])
            # 4. recursive sums (3.33)-(3.35); lower triangles of R and F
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
            # 5. equilibrate, Cholesky with pivot floor (+ damping)
            for a in range(n):
                raa = R[a, a]
                Dsc[a] = 1.0 / math.sqrt(raa) if raa > 1e-300 else 1.0
            for jj in range(n):
                s = R[jj, jj] * Dsc[jj] * Dsc[jj] + damp
                for kk in range(jj):
                    s -= L[jj, kk] * L[jj, kk]
                if not (s > rcond):
                    s = rcond
                ljj = math.sqrt(s)
                L[jj, jj] = ljj
                for ii in range(jj + 1, n):
                    s = R[ii, jj] * Dsc[ii] * Dsc[jj]
                    for kk in range(jj):
                        s -= L[ii, kk] * L[jj, kk]
                    L[ii, jj] = s / ljj
            # forward substitution: L Y = D Q
            for a in range(n):
                for b in range(d):
                    s = Dsc[a] * Q[a, b]
                    for kk in range(a):
                        s -= L[a, kk] * Y[kk, b]
                    Y[a, b] = s / L[a, a]
            # back substitution: L^T Z = Y ; Theta_I = D Z (3.23)
            for a in range(n - 1, -1, -1):
                for b in range(d):
                    s = Y[a, b]
                    for kk in range(a + 1, n):
                        s -= L[kk, a] * Z[kk, b]
                    Z[a, b] = s / L[a, a]
            for a in range(n):
                for b in range(d):
                    theta[a, b] = Dsc[a] * Z[a, b]
            # residual matrix S = F - Q^T R^-1 Q = F - Y^T Y (3.25)
            for a in range(d):
                for b in range(a + 1):
                    s = F[a, b]
                    for kk in range(n):
                        s -= Y[kk, a] * Y[kk, b]
                    S[a, b] = s
                    S[b, a] = s
            # Cholesky of S + floor I (pivot floor keeps it positive definite); the
            # floor is absolute plus relative to the weighted force power tr(F)/d
            trF = 0.0
            for jj in range(d):
                trF += F[jj, jj]
            sfloor = sfloor0 + srel * trF / d
            for jj in range(d):
                s = S[jj, jj] + sfloor
                for kk in range(jj):
                    s -= Ls[jj, kk] * Ls[jj, kk]
                if not (s > sfloor):
                    s = sfloor
                ljj = math.sqrt(s)
                Ls[jj, jj] = ljj
                for ii in range(jj + 1, d):
                    s = S[ii, jj]
                    for kk in range(jj):
                        s -= Ls[ii, kk] * Ls[jj, kk]
                    Ls[ii, jj] = s / ljj
            for jj in range(d):
                Lsinv[jj, jj] = 1.0 / Ls[jj, jj]
                for ii in range(jj + 1, d):
                    s = 0.0
                    for kk in range(jj, ii):
                        s += Ls[ii, kk] * Lsinv[kk, jj]
                    Lsinv[ii, jj] = -s / Ls[ii, ii]
            # G = L^-1 D: psi^T R^-1 psi = |G psi|^2, diag(R^-1)_r = sum_i G_ir^2
            for jj in range(n):
                Linv[jj, jj] = 1.0 / L[jj, jj]
                for ii in range(jj + 1, n):
                    s = 0.0
                    for kk in range(jj, ii):
                        s += L[ii, kk] * Linv[kk, jj]
                    Linv[ii, jj] = -s / L[ii, ii]
            for a in range(n):
                for b in range(a + 1):
                    G[a, b] = Linv[a, b] * Dsc[b]
            for b in range(n):
                s = 0.0
                for a in range(b, n):
                    s += G[a, b] * G[a, b]
                dR[b] = s
            # 6. uncertainty sigma_rb = sqrt(A S_bb [R^-1]_rr) (3.29, docs/theory.md §2.5)
            for b in range(d):
                sbb = S[b, b]
                if sbb < 0.0:
                    sbb = 0.0
                sbb += sfloor
                for a in range(n):
                    sigma[a, b] = math.sqrt(A * sbb * dR[a])
            # output check phi_hat = Theta_I^T psi_I (2.9)
            for b in range(d):
                s = 0.0
                for a in range(n):
                    s += theta[a, b] * psi[a]
                phihat[b] = s
            # 7. referential past instant kappa (3.36) and mismatch e (3.41)
            i0 = ist[I_I0]
            lo = k - W
            if lo < i0:
                lo = i0
            if k - 1 >= lo:
                kp = ist[I_KP]
                if kp < lo:
                    kp = lo
                if ucum - ring_u[kp % W] >= U:
                    while kp + 1 <= k - 1 and ucum - ring_u[(kp + 1) % W] >= U:
                        kp += 1
                    kappa = kp
                ist[I_KP] = kp
            if kappa >= 0 and ring_u[kappa % W] - fs[S_URESET] >= margin:
                slot = kappa % W
                for b in range(d):
                    s = phi[b]
                    for a in range(n):
                        s -= ring_theta[slot, a, b] * psi[a]
                    res[b] = s
                num = 0.0
                for a in range(d):
                    s = 0.0
                    for b in range(a + 1):
                        s += ring_ls[slot, a, b] * res[b]
                    num += s * s
                den = 0.0
                for a in range(n):
                    s = 0.0
                    for b in range(a + 1):
                        s += ring_g[slot, a, b] * psi[b]
                    den += s * s
                e = num / (A * den)
            else:
                kappa = -1
            if detector == DET_MODEL:
                if e > 1.0:  # False for NaN
                    if ist[I_KRUN] < 0:
                        ist[I_KRUN] = k
                    if ist[I_KRUN] <= kappa + 1:
                        # e > 1 at every instant kappa+1..k: discontinuity at kappa
                        n_ev = _emit(ev, n_ev, EV_MODEL, kappa, k, ring_t[kappa % W], tk)
                        detected = True
                else:
                    ist[I_KRUN] = -1
        else:
            for a in range(n):
                for b in range(d):
                    theta[a, b] = np.nan
                    sigma[a, b] = np.nan
            for b in range(d):
                phi[b] = np.nan
                phihat[b] = np.nan
        # 8'. Method 1: force-norm threshold, boundaries at the noise floor
        nf2 = 0.0
        for j in range(d):
            nf2 += f[j] * f[j]
        nf = math.sqrt(nf2)
        if k == 0:
            fs[S_T0] = tk
        if detector == DET_MODEL:
            ist[I_CONTACT] = 1 if nf > thr else 0
        else:
            if floor_fixed >= 0.0:
                level = floor_fixed
            elif fs[S_FCOUNT] >= 1.0:
                level = fs[S_FMEAN] + nsig * math.sqrt(fs[S_FM2] / fs[S_FCOUNT])
            else:
                level = 0.0
            # a no-contact level of exactly 0 (noise-free data) would place a
            # release at the end of any filter tail: keep the physical minimum
            if level < level_min:
                level = level_min
            if level > thr:
                level = thr
            if k == 0:
                ist[I_CONTACT] = 1 if nf > thr else 0
            elif ist[I_CONTACT] == 1 and not (nf > thr):
                # contact lost: reset now, boundary when the force is back at the floor
                ist[I_CONTACT] = 0
                ist[I_PENDING] = 1
                ist[I_PEND_DET] = k
                fs[S_PEND_T] = tk
                fs[S_PENDMIN_V] = nf
                ist[I_PENDMIN] = k
                fs[S_PENDMIN_T] = tk
                detected = True
            if ist[I_CONTACT] == 0:
                if ist[I_PENDING] == 1:
                    if nf <= level:
                        # release confirmed now (onset k-1, the last sample above the
                        # no-contact level; detection k, always after the onset); the
                        # estimator is reset again so that no contact fit carries
                        # over into the free motion
                        n_ev = _emit(ev, n_ev, EV_LOSS, k - 1, k, fs[S_TPREV], tk)
                        ist[I_PENDING] = 0
                        ist[I_LASTB] = k - 1
                        fs[S_LASTB_T] = fs[S_TPREV]
                        detected = True
                    elif nf < fs[S_PENDMIN_V]:
                        fs[S_PENDMIN_V] = nf
                        ist[I_PENDMIN] = k
                        fs[S_PENDMIN_T] = tk
                if nf > thr and k > 0:
                    if ist[I_PENDING] == 1:
                        # back above the threshold before the force returned to the
                        # no-contact level: contact was never lost (threshold chatter);
                        # reset as the thesis does, but report no discontinuity
                        ist[I_PENDING] = 0
                    else:
                        onset = ist[I_LASTFLOOR]
                        onset_t = fs[S_LASTFLOOR_T]
                        if ist[I_LASTB] > onset:
                            onset = ist[I_LASTB]
                            onset_t = fs[S_LASTB_T]
                        if onset < 0:
                            onset = 0
                            onset_t = fs[S_T0]
                        n_ev = _emit(ev, n_ev, EV_GAIN, onset, k, onset_t, tk)
                    ist[I_CONTACT] = 1
                    detected = True
                elif not (nf > thr):
                    if nf <= level:
                        ist[I_LASTFLOOR] = k
                        fs[S_LASTFLOOR_T] = tk
                    if floor_fixed < 0.0 and ist[I_PENDING] == 0 and (
                        fs[S_FCOUNT] < warm or nf <= level
                    ):
                        # Welford update of the free-phase force-norm statistics
                        fs[S_FCOUNT] += 1.0
                        delta = nf - fs[S_FMEAN]
                        fs[S_FMEAN] += delta / fs[S_FCOUNT]
                        fs[S_FM2] += delta * (nf - fs[S_FMEAN])
        # reset of R, Q, F on a discontinuity (docs/theory.md §2.7 step 5)
        if detected:
            reset_rls(R, Q, F, eps)
            ist[I_I0] = k + 1
            ist[I_KP] = k + 1
            ist[I_KRUN] = -1
            fs[S_URESET] = ucum
        elif k >= 2 and k >= ist[I_I0]:
            slot = k % W
            ring_u[slot] = ucum
            ring_t[slot] = tk
            for a in range(n):
                for b in range(d):
                    ring_theta[slot, a, b] = theta[a, b]
                for b in range(a + 1):
                    ring_g[slot, a, b] = G[a, b]
            for a in range(d):
                for b in range(a + 1):
                    ring_ls[slot, a, b] = Lsinv[a, b]
        # per-sample outputs (decimated)
        if k % dec == 0:
            out_k[o] = k
            out_t[o] = tk
            for a in range(n):
                for b in range(d):
                    out_theta[o, a, b] = theta[a, b]
                    out_sigma[o, a, b] = sigma[a, b]
            out_e[o] = e
            out_du[o] = du
            out_speed[o] = speed
            for b in range(d):
                out_phi[o, b] = phi[b] if k >= 2 else np.nan
                out_phihat[o, b] = phihat[b]
                out_pos[o, b] = p[b]
            out_kappa[o] = kappa
            out_contact[o] = ist[I_CONTACT]
            o += 1
        # shift the buffers
        for j in range(d):
            hist[H_F2, j] = hist[H_F1, j]
            hist[H_F1, j] = f[j]
            hist[H_P2, j] = hist[H_P1, j]
            hist[H_P1, j] = p[j]
        fs[S_TPREV] = tk
        ist[I_K] = k + 1
        i += 1
        if n_ev + 3 > ev_cap:
            break
    return i, o, n_ev
