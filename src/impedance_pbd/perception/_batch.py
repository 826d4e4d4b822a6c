"""Batch least squares on a segment (thesis (3.42)-(3.44)).

``Phi = Psi Theta`` is solved with the Moore-Penrose pseudo-inverse (3.44), in
the well-conditioned ``psi_I`` parametrisation (so the result is ``Theta_I``
directly).  The rows are accumulated by a chunked QR factorisation of
``[Psi_I Phi]``, so memory does not grow with the segment length and the
normal equations (which square the condition number) are never formed.

Uncertainty: the same measure as the recursive estimator (3.29), with uniform
weights ``1/N``: ``R = Psi^T Psi / N``, ``S = (Phi - Psi Theta)^T (Phi - Psi
Theta) / N`` and ``sigma_rb = sqrt(A S_bb [R^{-1}]_rr)``.  Singular values of
the column-equilibrated ``Psi`` below ``sqrt(rcond)`` times the largest are
dropped from the pseudo-inverse (3.44) and floored at that value in
``R^{-1}``, so unexcited directions get a large, finite uncertainty.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from impedance_pbd.errors import InputError
from impedance_pbd.perception._params import EstimatorParams
from impedance_pbd.perception._regression import (
    ParameterBlocks,
    theta_from_theta_I,
    tustin_rows,
)
from impedance_pbd.perception._vsf import virtual_soft_finger

__all__ = ["BatchEstimate", "batch_estimate", "batch_from_vsf"]

_CHUNK = 65536


@dataclass(frozen=True)
class BatchEstimate(ParameterBlocks):
    """Batch estimate of one segment (``d`` components, ``n = 1 + 3d``).

    Attributes
    ----------
    theta_I : ndarray, shape (n, d)
        ``[c^T; K^T; B^T; M^T]`` (3.18).
    sigma_I : ndarray, shape (n, d)
        Uncertainty (half-width) of every element (3.29).
    S : ndarray, shape (d, d)
        Residual matrix per row (``residual_floor`` added), N^2.
    R_inv : ndarray, shape (n, n)
        ``(Psi_I^T Psi_I / N)^{-1}`` (floored), so that ``Pi = S kron R_inv``.
    n_rows : int
        Number of regression rows ``N``.
    rank : int
        Numerical rank of ``Psi_I``.
    residual_rms : ndarray, shape (d,)
        RMS of ``phi - Theta^T psi``, N.
    sample_time : float
        s.
    A : float
        Size of the confidence ellipsoid used for ``sigma_I``.
    """

    theta_I: np.ndarray
    sigma_I: np.ndarray
    S: np.ndarray
    R_inv: np.ndarray
    n_rows: int
    rank: int
    residual_rms: np.ndarray
    sample_time: float
    A: float

    @property
    def theta(self) -> np.ndarray:
        """Raw Tustin parameter matrix ``Theta = T Theta_I`` (3.16)."""
        return theta_from_theta_I(self.theta_I, self.sample_time)


def _rows(p: np.ndarray, f: np.ndarray, k0: int, k1: int, ts: float) -> np.ndarray:
    """Augmented regression rows ``[psi_I,k^T phi_k^T]`` for ``k0 <= k < k1``."""
    psi, phi = tustin_rows(p, f, k0, k1, ts)
    return np.hstack([psi, phi])


def batch_from_vsf(
    p_vsf: np.ndarray,
    force: np.ndarray,
    sample_time: float,
    A: float,
    start: int = 0,
    stop: int | None = None,
    rcond: float = 1e-12,
    residual_floor: float = 1e-12,
) -> BatchEstimate:
    """Batch least squares (3.44) on VSF positions of the identified components.

    Parameters
    ----------
    p_vsf : array, shape (n_samples, d)
        Identification positions ``p = p_r + dp_v`` (3.7), m.
    force : array, shape (n_samples, d)
        Force applied to the environment, N.
    sample_time : float
        s.
    A : float
        Size of the confidence ellipsoid for the uncertainty.
    start, stop : int
        Segment ``[start, stop)``; the regression rows are ``start + 2 <= k < stop``
        so that no row mixes samples from before the segment.
    rcond : float
        Relative floor on the eigenvalues of the equilibrated ``R`` (singular
        values of ``Psi`` below ``sqrt(rcond)`` times the largest).
    residual_floor : float
        Added to the diagonal of ``S``, N^2 (as in the recursive estimator).

    Returns
    -------
    BatchEstimate
    """
    p = np.asarray(p_vsf, dtype=float)
    f = np.asarray(force, dtype=float)
    n_all, d = p.shape
    stop = n_all if stop is None else int(stop)
    n = 1 + 3 * d
    k0 = int(start) + 2
    n_rows = stop - k0
    if n_rows < n:
        raise InputError(
            f"batch segment [{start}, {stop}): expected at least {n + 2} samples for "
            f"{n} parameters per component, got {stop - int(start)}"
        )
    ts = float(sample_time)
    Rtop = np.zeros((0, n + d))
    for a in range(k0, stop, _CHUNK):
        b = min(stop, a + _CHUNK)
        block = np.vstack([Rtop, _rows(p, f, a, b, ts)])
        Rtop = cast(np.ndarray, np.linalg.qr(block, mode="r"))  # mode "r": R alone, an array
    if Rtop.shape[0] < n + d:
        Rtop = np.vstack([Rtop, np.zeros((n + d - Rtop.shape[0], n + d))])
    R11 = Rtop[:n, :n]
    R12 = Rtop[:n, n:]
    R22 = Rtop[n : n + d, n:]
    # column equilibration: Psi = Psi_s diag(cn)
    cn = np.linalg.norm(R11, axis=0)
    cn = np.where(cn > 0.0, cn, 1.0)
    U, s, Vt = np.linalg.svd(R11 / cn, full_matrices=False)
    tol = np.sqrt(rcond) * (s[0] if s[0] > 0 else 1.0)
    keep = s > tol
    rank = int(np.sum(keep))
    s_inv = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
    theta_s = Vt.T @ (s_inv[:, None] * (U.T @ R12))  # pseudo-inverse (3.44)
    theta_I = theta_s / cn[:, None]
    res_top = R12 - R11 @ theta_I
    resid = res_top.T @ res_top + R22.T @ R22  # (Phi - Psi Theta)^T (Phi - Psi Theta)
    resid = 0.5 * (resid + resid.T)
    S = resid / n_rows + residual_floor * np.eye(d)
    s_f = np.maximum(s, tol)
    V = Vt.T / cn[:, None]
    R_inv = n_rows * (V / s_f**2) @ V.T  # (Psi^T Psi / N)^{-1}, floored
    sigma_I = np.sqrt(A * np.outer(np.diag(R_inv), np.maximum(np.diag(S), 0.0)))
    rms = np.sqrt(np.maximum(np.diag(resid), 0.0) / n_rows)
    return BatchEstimate(
        theta_I=theta_I,
        sigma_I=sigma_I,
        S=S,
        R_inv=R_inv,
        n_rows=int(n_rows),
        rank=rank,
        residual_rms=rms,
        sample_time=ts,
        A=float(A),
    )


def batch_estimate(
    position: np.ndarray,
    force: np.ndarray,
    params: EstimatorParams | None = None,
    start: int = 0,
    stop: int | None = None,
) -> BatchEstimate:
    """Batch least squares (3.42)-(3.44) of a segment of a log.

    Parameters
    ----------
    position : array, shape (n_samples, 3)
        Real end-effector position, base frame, m.
    force : array, shape (n_samples, 3)
        Force applied to the environment, base frame, N.
    params : EstimatorParams
        Axes, VSF, ``A``, ``rcond``, ``residual_floor``, ``sample_time``.
    start, stop : int
        Segment ``[start, stop)`` of the samples; the VSF is run from sample
        0 so that it matches the recursive estimator.

    Returns
    -------
    BatchEstimate
    """
    prm = params if params is not None else EstimatorParams()
    pos = np.asarray(position, dtype=float)
    frc = np.asarray(force, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or frc.shape != pos.shape:
        raise InputError(
            f"position, force: expected two arrays of shape (n, 3), got {pos.shape} and {frc.shape}"
        )
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(frc))):
        raise InputError("position, force: expected finite values, got NaN or Inf")
    ax = list(prm.axes)
    f = frc[:, ax]
    p = pos[:, ax] + virtual_soft_finger(f, prm.K_v, prm.B_v, prm.sample_time)
    return batch_from_vsf(p, f, prm.sample_time, prm.A, start, stop, prm.rcond,
                          prm.residual_floor)
