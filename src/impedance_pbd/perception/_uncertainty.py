"""Forgetting, least-squares and uncertainty formulas as plain numpy functions.

These read like the thesis's equations and serve the reference implementation
(:mod:`._oracle`) and the batch estimator.  The compiled kernel implements
the same formulas with a Cholesky factorisation.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "forgetting_distance",
    "rls_update",
    "weighted_ls",
    "parameter_uncertainty",
    "mismatch_measure",
    "functional_uncertainty",
]


def forgetting_distance(
    p_k: np.ndarray, p_k1: np.ndarray, X_H: float, T_H: float, sample_time: float
) -> float:
    """``du_k = min(T_s/T_H, |p_k - p_{k-1}| / X_H)`` (3.32).

    The forgetting factor is ``r_k = 2^-du_k`` (3.31).
    """
    return float(min(sample_time / T_H, float(np.linalg.norm(np.asarray(p_k) - p_k1)) / X_H))


def rls_update(
    R: np.ndarray, Q: np.ndarray, F: np.ndarray, psi: np.ndarray, phi: np.ndarray, r: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Recursive sums with forgetting factor ``r`` (3.33)-(3.35).

    ``R_k = r R + (1-r) psi psi^T``, ``Q_k = r Q + (1-r) psi phi^T``,
    ``F_k = r F + (1-r) phi phi^T``.
    """
    w = 1.0 - r
    return (
        r * R + w * np.outer(psi, psi),
        r * Q + w * np.outer(psi, phi),
        r * F + w * np.outer(phi, phi),
    )


def weighted_ls(
    R: np.ndarray, Q: np.ndarray, F: np.ndarray, damping: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Estimate (3.23) and residual matrix (3.25).

    ``Theta = (R + damping diag(R))^{-1} Q`` (plain (3.23) for ``damping = 0``,
    Levenberg-Marquardt damping otherwise) and ``S = F - Q^T Theta``.
    """
    Rd = R + damping * np.diag(np.diag(R))
    theta = np.linalg.solve(Rd, Q)
    S = F - Q.T @ theta
    return theta, 0.5 * (S + S.T)


def parameter_uncertainty(R_inv_diag: np.ndarray, S_diag: np.ndarray, A: float) -> np.ndarray:
    """Half-widths ``sigma_rb = sqrt(A S_bb [R^{-1}]_rr)`` (3.29, docs/theory.md §2.5).

    Parameters
    ----------
    R_inv_diag : array, shape (n,)
        Diagonal of ``(T^T R T)^{-1}`` (the inverse of ``R`` in the ``psi_I``
        parametrisation).
    S_diag : array, shape (d,)
        Diagonal of the residual matrix ``S``, N^2.
    A : float
        Size of the confidence ellipsoid (3.28).

    Returns
    -------
    ndarray, shape (n, d)
        Uncertainty of each element of ``Theta_I``.
    """
    return np.sqrt(A * np.outer(R_inv_diag, S_diag))


def mismatch_measure(
    phi: np.ndarray,
    psi: np.ndarray,
    theta_kappa: np.ndarray,
    R_kappa: np.ndarray,
    S_kappa: np.ndarray,
    A: float,
) -> float:
    """Model-mismatch measure ``e_k,kappa`` (3.41).

    ``e = (phi~^T S_kappa^-1 phi~) / (A psi^T R_kappa^-1 psi)`` with
    ``phi~ = phi_k - Theta_kappa^T psi_k`` (3.37).  ``e > 1`` means the present
    data are outside the confidence set of the model of instant kappa.
    """
    res = phi - theta_kappa.T @ psi
    num = float(res @ np.linalg.solve(S_kappa, res))
    den = float(psi @ np.linalg.solve(R_kappa, psi))
    return num / (A * den)


def functional_uncertainty(
    G: np.ndarray, S: np.ndarray, R_inv: np.ndarray, A: float
) -> float:
    """Half-width of a linear function ``sum(G * Theta_I)`` over the ellipsoid (3.28).

    With ``Pi = S kron R^{-1}`` (3.29), the extreme values of ``vec(G)^T
    vec(Theta_I)`` on ``vec(dTheta)^T Pi^{-1} vec(dTheta) <= A`` are
    ``+- sqrt(A vec(G)^T Pi vec(G))``.  For a single element this is
    :func:`parameter_uncertainty`; for the stiffness along a normal ``n``
    (``G`` = ``n n^T`` in the K block) it is
    ``sqrt(A (n^T S n)(n^T [R^{-1}]_KK n))``.

    Parameters
    ----------
    G : array, shape (n, d)
    S : array, shape (d, d)
    R_inv : array, shape (n, n)
    A : float
    """
    G = np.asarray(G, dtype=float)
    val = float(np.einsum("ab,rs,ra,sb->", S, R_inv, G, G))
    return float(np.sqrt(A * max(val, 0.0)))
