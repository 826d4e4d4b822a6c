"""Tustin regression of the local linear model (thesis (3.5), (3.8)-(3.18)).

Plain numpy functions that read like the thesis's equations.  The compiled
estimator (:mod:`._kernel`) implements the same formulas sample by sample.

Layout of the parameter matrices (``d`` identified components, ``n = 1 + 3d``):

* ``Theta_I = [c^T; K^T; B^T; M^T]``, shape ``(n, d)`` (3.18).  Row ``1 + a``,
  column ``b`` of the K block is ``dF_b/dp_a`` (docs/theory.md §2.3 index convention).
* ``Theta = T Theta_I`` (3.16) with ``T = blockdiag(4, T_1 kron I_d)`` (3.17).
"""

from __future__ import annotations

import numpy as np

__all__ = ["tustin_rows",
    "tustin_block",
    "tustin_matrix",
    "tustin_matrix_inverse",
    "model_output",
    "regressor",
    "regressor_I",
    "theta_from_theta_I",
    "theta_I_from_theta",
    "split_theta_I",
    "join_theta_I",
]


def tustin_block(sample_time: float) -> np.ndarray:
    """The 3x3 matrix ``T_1`` of (3.12).

    Parameters
    ----------
    sample_time : float
        ``T_s``, s.

    Returns
    -------
    ndarray, shape (3, 3)
        ``[L_1 L_2 L_3]^T = (T_1 kron I) [K B M]^T`` (3.11).
    """
    ts = float(sample_time)
    return np.array(
        [
            [1.0, 2.0 / ts, 4.0 / ts**2],
            [2.0, 0.0, -8.0 / ts**2],
            [1.0, -2.0 / ts, 4.0 / ts**2],
        ]
    )


def tustin_matrix(n_axes: int, sample_time: float) -> np.ndarray:
    """The matrix ``T = blockdiag(4, T_1 kron I_d)`` of (3.17).

    Parameters
    ----------
    n_axes : int
        Number d of identified components (1 to 3).
    sample_time : float
        T_s, s.

    Returns
    -------
    ndarray, shape (1 + 3 d, 1 + 3 d)
    """
    d = int(n_axes)
    n = 1 + 3 * d
    T = np.zeros((n, n))
    T[0, 0] = 4.0
    T[1:, 1:] = np.kron(tustin_block(sample_time), np.eye(d))
    return T


def tustin_matrix_inverse(n_axes: int, sample_time: float) -> np.ndarray:
    """Closed-form ``T^{-1} = blockdiag(1/4, T_1^{-1} kron I_d)`` (docs/theory.md §2.3).

    Parameters
    ----------
    n_axes : int
        Number d of identified components (1 to 3).
    sample_time : float
        T_s, s.

    Returns
    -------
    ndarray, shape (1 + 3 d, 1 + 3 d)
    """
    ts = float(sample_time)
    t1inv = np.array(
        [
            [0.25, 0.25, 0.25],
            [ts / 4.0, 0.0, -ts / 4.0],
            [ts**2 / 16.0, -(ts**2) / 16.0, ts**2 / 16.0],
        ]
    )
    d = int(n_axes)
    n = 1 + 3 * d
    Ti = np.zeros((n, n))
    Ti[0, 0] = 0.25
    Ti[1:, 1:] = np.kron(t1inv, np.eye(d))
    return Ti


def model_output(f_k: np.ndarray, f_k1: np.ndarray, f_k2: np.ndarray) -> np.ndarray:
    """Model output ``phi_k = f_k + 2 f_{k-1} + f_{k-2}`` (3.14), N.

    Parameters
    ----------
    f_k, f_k1, f_k2 : array, shape (d,)
        Forces at k, k-1, k-2, N.
    """
    return np.asarray(f_k) + 2.0 * np.asarray(f_k1) + np.asarray(f_k2)


def regressor(p_k: np.ndarray, p_k1: np.ndarray, p_k2: np.ndarray) -> np.ndarray:
    """Raw regression vector ``psi_k = [1, p_k, p_{k-1}, p_{k-2}]`` (3.15).

    Parameters
    ----------
    p_k, p_k1, p_k2 : array, shape (d,)
        VSF positions at k, k-1, k-2, m.

    Parameters
    ----------
    p_k, p_k1, p_k2 : array, shape (d,)
        VSF positions at k, k-1, k-2, m.
    sample_time : float
        T_s, s.

    Returns
    -------
    ndarray, shape (1 + 3 d,)
    """
    return np.concatenate([[1.0], p_k, p_k1, p_k2])


def regressor_I(
    p_k: np.ndarray, p_k1: np.ndarray, p_k2: np.ndarray, sample_time: float
) -> np.ndarray:
    """Well-conditioned regression vector ``psi_I,k = T^T psi_k`` (docs/theory.md §2.3).

    ``psi_I = [4, p_k + 2p_{k-1} + p_{k-2}, (2/T_s)(p_k - p_{k-2}),
    (4/T_s^2)(p_k - 2p_{k-1} + p_{k-2})]`` so that
    ``Theta^T psi = Theta_I^T psi_I``.

    Parameters
    ----------
    p_k, p_k1, p_k2 : array, shape (d,)
        VSF positions at k, k-1, k-2, m.
    sample_time : float
        T_s, s.

    Returns
    -------
    ndarray, shape (1 + 3 d,)
    """
    p_k = np.asarray(p_k, dtype=float)
    p_k1 = np.asarray(p_k1, dtype=float)
    p_k2 = np.asarray(p_k2, dtype=float)
    ts = float(sample_time)
    return np.concatenate(
        [
            [4.0],
            p_k + 2.0 * p_k1 + p_k2,
            (2.0 / ts) * (p_k - p_k2),
            (4.0 / ts**2) * (p_k - 2.0 * p_k1 + p_k2),
        ]
    )


def theta_from_theta_I(theta_I: np.ndarray, sample_time: float) -> np.ndarray:
    """``Theta = T Theta_I`` (3.16); works on ``(..., n, d)`` stacks.

    Parameters
    ----------
    theta_I : array, shape (..., 1 + 3 d, d)
        ``[c^T; K^T; B^T; M^T]`` (N, N/m, N s/m, kg).
    sample_time : float
        T_s, s.

    Parameters
    ----------
    theta : array, shape (..., 1 + 3 d, d)
        Tustin parameters Theta.
    sample_time : float
        T_s, s.

    Returns
    -------
    array, same shape: the Tustin parameters Theta."""
    theta_I = np.asarray(theta_I, dtype=float)
    d = theta_I.shape[-1]
    return tustin_matrix(d, sample_time) @ theta_I


def theta_I_from_theta(theta: np.ndarray, sample_time: float) -> np.ndarray:
    """``Theta_I = T^{-1} Theta``: recover ``[c^T; K^T; B^T; M^T]`` (docs/theory.md §2.3).

    Equivalent to ``c^T = theta_0/4``, ``K^T = (Th_1+Th_2+Th_3)/4``,
    ``B^T = T_s (Th_1-Th_3)/4``, ``M^T = T_s^2 (Th_1-Th_2+Th_3)/16``.

    Parameters
    ----------
    theta : array, shape (..., 1 + 3 d, d)
        Tustin parameters Theta.
    sample_time : float
        T_s, s.
    """
    theta = np.asarray(theta, dtype=float)
    d = theta.shape[-1]
    return tustin_matrix_inverse(d, sample_time) @ theta


def split_theta_I(
    theta_I: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split ``Theta_I`` (..., 1 + 3d, d) into c (..., d), K, B, M (..., d, d).

    The returned K, B, M keep the ``Theta_I`` layout (row = position
    component a, column = force component b), i.e. they are ``K^T`` etc. in
    the notation ``f = c + K p + ...`` of (3.5).

    Parameters
    ----------
    theta_I : array, shape (..., 1 + 3 d, d)

    Returns
    -------
    c : array, shape (..., d), N
    K, B, M : arrays, shape (..., d, d), N/m, N s/m, kg
    """
    theta_I = np.asarray(theta_I)
    d = theta_I.shape[-1]
    c = theta_I[..., 0, :]
    K = theta_I[..., 1 : 1 + d, :]
    B = theta_I[..., 1 + d : 1 + 2 * d, :]
    M = theta_I[..., 1 + 2 * d : 1 + 3 * d, :]
    return c, K, B, M


def join_theta_I(c: np.ndarray, K: np.ndarray, B: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Inverse of :func:`split_theta_I`: stack ``[c; K; B; M]`` (Theta_I layout)."""
    c = np.asarray(c, dtype=float)
    return np.concatenate([c[..., None, :], K, B, M], axis=-2)


class ParameterBlocks:
    """Mixin: the c, K, B, M blocks (and their uncertainties) of ``theta_I``.

    For classes with ``theta_I`` and ``sigma_I`` arrays of shape (..., 1 + 3 d, d);
    the blocks keep the Theta_I layout (``K[..., a, b] = dF_b/dp_a``).  Units: c in
    N, K in N/m, B in N s/m, M in kg.
    """

    theta_I: np.ndarray
    sigma_I: np.ndarray

    @property
    def c(self) -> np.ndarray:
        """Bias, shape (..., d), N."""
        return split_theta_I(self.theta_I)[0]

    @property
    def K(self) -> np.ndarray:
        """Stiffness, shape (..., d, d), ``K[..., a, b] = dF_b/dp_a``, N/m."""
        return split_theta_I(self.theta_I)[1]

    @property
    def B(self) -> np.ndarray:
        """Damping, shape (..., d, d), N s/m."""
        return split_theta_I(self.theta_I)[2]

    @property
    def M(self) -> np.ndarray:
        """Inertia, shape (..., d, d), kg."""
        return split_theta_I(self.theta_I)[3]

    @property
    def sigma_c(self) -> np.ndarray:
        """Uncertainty of c, N."""
        return split_theta_I(self.sigma_I)[0]

    @property
    def sigma_K(self) -> np.ndarray:
        """Uncertainty of K, N/m."""
        return split_theta_I(self.sigma_I)[1]

    @property
    def sigma_B(self) -> np.ndarray:
        """Uncertainty of B, N s/m."""
        return split_theta_I(self.sigma_I)[2]

    @property
    def sigma_M(self) -> np.ndarray:
        """Uncertainty of M, kg."""
        return split_theta_I(self.sigma_I)[3]


def tustin_rows(p: np.ndarray, f: np.ndarray, k0: int, k1: int, ts: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Regression rows ``psi_I,k`` (3.15) and outputs ``phi_k`` (3.14), ``k0 <= k < k1``.

    Parameters
    ----------
    p, f : array, shape (n, d)
        VSF positions (m) and forces (N).
    k0, k1 : int
        Row range (``k0 >= 2``).
    ts : float
        s.

    Returns
    -------
    psi : ndarray, shape (k1 - k0, 1 + 3 d)
    phi : ndarray, shape (k1 - k0, d)
    """
    pk, p1, p2 = p[k0:k1], p[k0 - 1 : k1 - 1], p[k0 - 2 : k1 - 2]
    m = k1 - k0
    psi = np.hstack([np.full((m, 1), 4.0), pk + 2.0 * p1 + p2, (2.0 / ts) * (pk - p2),
                     (4.0 / ts**2) * (pk - 2.0 * p1 + p2)])
    phi = f[k0:k1] + 2.0 * f[k0 - 1 : k1 - 1] + f[k0 - 2 : k1 - 2]
    return psi, phi
