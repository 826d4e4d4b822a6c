"""Plain-Python/numpy reference of the recursive estimator (the test oracle).

A direct transcription of docs/theory.md §2.11 with the thesis's formulas
(:mod:`._regression`, :mod:`._uncertainty`): ``numpy.linalg.solve``
instead of the kernel's Cholesky factorisation, the full history of the
models instead of a ring buffer, and a binary search (``searchsorted``) for
kappa instead of a monotone pointer.  Slow; for small tests only.
It does not apply the kernel's pivot floor, so use it with persistently
exciting data.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from impedance_pbd.perception._params import EstimatorParams
from impedance_pbd.perception._regression import model_output, regressor_I
from impedance_pbd.perception._uncertainty import (
    forgetting_distance,
    mismatch_measure,
    parameter_uncertainty,
    rls_update,
    weighted_ls,
)
from impedance_pbd.perception._vsf import virtual_soft_finger

__all__ = ["recursive_reference"]


def recursive_reference(
    t: np.ndarray, position: np.ndarray, force: np.ndarray, params: EstimatorParams
) -> dict[str, object]:
    """Run the reference estimator.

    Parameters
    ----------
    t : array, shape (n_samples,)
    position, force : array, shape (n_samples, 3)
    params : EstimatorParams

    Returns
    -------
    dict
        ``theta_I, sigma_I`` (n_samples, n, d), ``e, du, speed`` (n_samples,),
        ``kappa`` (n_samples,), ``phi, phi_hat, position`` (n_samples, d),
        ``contact`` (n_samples,), ``events`` list of
        ``(onset, detection, kind)`` with kind "model"/"contact"/"release".
    """
    prm = params
    ax = list(prm.axes)
    pr = np.asarray(position, float)[:, ax]
    fr = np.asarray(force, float)[:, ax]
    N = len(t)
    d = prm.n_axes
    n = prm.n_regressors
    ts = prm.sample_time
    W = prm.kappa_window_samples

    out: dict[str, Any] = dict(_empty_outputs(N, n, d))
    (out_theta, out_sigma, out_e, out_du, out_speed, out_kappa, out_phi, out_phihat, out_pos,
     out_contact) = out.values()
    events: list[tuple[int, int, str]] = []

    def fresh():
        return prm.reset_eps * np.eye(n), np.zeros((n, d)), prm.reset_eps * np.eye(d)

    R, Q, F = fresh()
    contact = False
    ucum = np.zeros(N)
    models: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    i0 = 2
    u_reset = 0.0
    k_run = None
    # 1. virtual soft finger (3.6)-(3.7), Tustin: the one implementation of the recursion
    # (checked against scipy's IIR filter in tests/test_perception_regression.py)
    p = pr + virtual_soft_finger(fr, prm.K_v, prm.B_v, ts)
    thresh = _ThresholdDetector(prm, events)

    for k in range(N):
        f_k = fr[k]
        out_pos[k] = p[k]
        if k >= 1:
            du = forgetting_distance(p[k], p[k - 1], prm.X_H, prm.T_H, ts)
            out_du[k] = du
            out_speed[k] = np.linalg.norm(p[k] - p[k - 1]) / ts
            ucum[k] = ucum[k - 1] + du
        detected = False
        if k >= 2:
            r = 2.0 ** (-out_du[k])
            phi = model_output(f_k, fr[k - 1], fr[k - 2])
            psi = regressor_I(p[k], p[k - 1], p[k - 2], ts)
            R, Q, F = rls_update(R, Q, F, psi, phi, r)
            theta, S = weighted_ls(R, Q, F, prm.damping)
            Rd = R + prm.damping * np.diag(np.diag(R))
            r_inv_diag = np.diag(np.linalg.inv(Rd))
            out_theta[k] = theta
            out_sigma[k] = parameter_uncertainty(
                r_inv_diag, np.maximum(np.diag(S), 0.0) + _floor(prm, F), prm.A
            )
            out_phi[k] = phi
            out_phihat[k] = theta.T @ psi
            # 7. referential past instant (3.36)
            kappa = _referential_instant(ucum, k, max(i0, k - W), prm.U)
            e = np.nan
            if kappa >= 0 and ucum[kappa] - u_reset >= prm.reset_margin:
                th_k, R_k, S_k = models[kappa]
                e = mismatch_measure(phi, psi, th_k, R_k, S_k, prm.A)
                out_kappa[k] = kappa
            out_e[k] = e
            if prm.detector == "model":
                if e > 1.0:
                    if k_run is None:
                        k_run = k
                    if k_run <= kappa + 1:
                        events.append((kappa, k, "model"))
                        detected = True
                else:
                    k_run = None
        # Method 1: force threshold with boundaries at the noise floor
        nf = float(np.linalg.norm(f_k))
        if prm.detector == "model":
            contact = nf > prm.force_threshold
        else:
            detected = thresh.step(k, nf) or detected
            contact = thresh.contact
        out_contact[k] = contact
        if detected:
            R, Q, F = fresh()
            i0 = k + 1
            u_reset = ucum[k]
            k_run = None
        elif k >= 2 and k >= i0:
            models[k] = (
                out_theta[k].copy(),
                R + prm.damping * np.diag(np.diag(R)),
                S + _floor(prm, F) * np.eye(d),
            )
            models.pop(k - W, None)
    out["events"] = events
    return out


def _empty_outputs(N: int, n: int, d: int) -> dict[str, np.ndarray]:
    """NaN / -1 / zero-filled outputs for ``N`` samples, ``n`` regressors, ``d`` axes."""
    return {
        "theta_I": np.full((N, n, d), np.nan),
        "sigma_I": np.full((N, n, d), np.nan),
        "e": np.full(N, np.nan),
        "du": np.full(N, np.nan),
        "speed": np.full(N, np.nan),
        "kappa": np.full(N, -1, dtype=np.int64),
        "phi": np.full((N, d), np.nan),
        "phi_hat": np.full((N, d), np.nan),
        "position": np.zeros((N, d)),
        "contact": np.zeros(N, dtype=bool),
    }


def _referential_instant(ucum: np.ndarray, k: int, lo: int, U: float) -> int:
    """Largest ``j`` in ``[lo, k)`` with ``U_k - U_j >= U`` (3.36) by binary search, or -1."""
    if k - 1 < lo:
        return -1
    cand = np.arange(lo, k)
    ok = ucum[k] - ucum[cand] >= U
    j = int(np.searchsorted(-ok.astype(int), 0, side="left")) - 1  # last True
    return int(cand[j]) if j >= 0 else -1


class _ThresholdDetector:
    """Method 1: force-norm threshold with boundaries at the noise floor (docs/theory.md §2.7).

    Appends ``(onset, detection, kind)`` to ``events``; the no-contact level is
    the fixed ``noise_floor`` or mean + ``noise_floor_sigmas`` std of the
    free-phase force norms (N).
    """

    def __init__(self, prm: EstimatorParams, events: list[tuple[int, int, str]]) -> None:
        self.prm = prm
        self.events = events
        self.contact = False
        self.pending: list | None = None  # [detection index, min value, min index]
        self.last_floor = -1
        self.last_boundary = -1
        self.floor_vals: list[float] = []

    def _level(self) -> float:
        prm = self.prm
        thr = prm.force_threshold
        if prm.noise_floor is not None:
            level = prm.noise_floor
        elif self.floor_vals:
            vals = self.floor_vals
            level = float(np.mean(vals) + prm.noise_floor_sigmas * np.std(vals))
        else:
            level = 0.0
        return min(max(level, prm.noise_floor_fraction * thr), thr)

    def step(self, k: int, nf: float) -> bool:
        """Sample ``k`` with force norm ``nf`` (N); True where the sums are reset."""
        prm = self.prm
        thr = prm.force_threshold
        level = self._level()
        detected = False
        if k == 0:
            self.contact = nf > thr
        elif self.contact and not nf > thr:
            self.contact = False
            self.pending = [k, nf, k]
            detected = True
        if self.contact:
            return detected
        if self.pending is not None:
            if nf <= level:
                self.events.append((k - 1, k, "release"))
                self.last_boundary = k - 1
                self.pending = None
                detected = True
            elif nf < self.pending[1]:
                self.pending[1:] = [nf, k]
        if nf > thr and k > 0:
            if self.pending is not None:
                self.pending = None  # chatter: never back at the no-contact level
            else:
                self.events.append((max(self.last_floor, self.last_boundary, 0), k, "contact"))
            self.contact = True
            detected = True
        elif not nf > thr:
            if nf <= level:
                self.last_floor = k
            if prm.noise_floor is None and self.pending is None and (
                len(self.floor_vals) < prm.noise_floor_warmup or nf <= level
            ):
                self.floor_vals.append(nf)
        return detected


def _floor(prm, F: np.ndarray) -> float:
    """Residual floor: absolute plus relative to the weighted force power tr(F)/d, N^2."""
    return prm.residual_floor + prm.residual_floor_relative * float(np.trace(F)) / F.shape[0]
