"""Virtual soft finger (V.S.F.), thesis (3.6)-(3.7), Tustin discretisation.

The measured force drives a simulated displacement ``dp_v`` of a virtual
visco-elastic fingertip, ``f = K_v dp_v + B_v d(dp_v)/dt`` (3.6), and the
identification uses ``p = p_r + dp_v`` (3.7).  The ODE is discretised with the
bilinear (Tustin) transform, the same map as the regression (3.9) (docs/theory.md §2.2):

    dp_v,k = [f_k + f_{k-1} + (2 B_v/T_s - K_v) dp_v,k-1] / (2 B_v/T_s + K_v)

The recursion starts from the static equilibrium ``dp_v,0 = f_0 / K_v``; this
equals the ``dp_v,0 = 0`` of docs/theory.md §2.2 whenever the log starts without force and avoids a
14 ms start transient when it starts with a force bias.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from impedance_pbd import defaults as D

__all__ = ["vsf_coefficients", "virtual_soft_finger"]


@njit(cache=True)
def vsf_coefficients(K_v: float, B_v: float, sample_time: float) -> tuple[float, float]:
    """Coefficients ``(a, b) = (2 B_v/T_s - K_v, 2 B_v/T_s + K_v)`` of the Tustin VSF."""
    two_b = 2.0 * B_v / sample_time
    return two_b - K_v, two_b + K_v


@njit(cache=True)
def _vsf_kernel(force: np.ndarray, K_v: float, B_v: float, sample_time: float) -> np.ndarray:
    n, d = force.shape
    a, b = vsf_coefficients(K_v, B_v, sample_time)
    out = np.empty((n, d))
    if n == 0:
        return out
    for j in range(d):
        out[0, j] = force[0, j] / K_v
    for k in range(1, n):
        for j in range(d):
            out[k, j] = (force[k, j] + force[k - 1, j] + a * out[k - 1, j]) / b
    return out


def virtual_soft_finger(
    force: np.ndarray, K_v: float = D.K_V, B_v: float = D.B_V,
    sample_time: float = D.SAMPLE_TIME
) -> np.ndarray:
    """Displacement of the virtual soft finger (3.6), Tustin-discretised.

    Parameters
    ----------
    force : array, shape (n_samples, n_dims)
        Force applied by the end-effector to the environment, N.
    K_v : float
        VSF stiffness, N/m.
    B_v : float
        VSF damping, N s/m.
    sample_time : float
        ``T_s``, s.

    Returns
    -------
    ndarray, shape (n_samples, n_dims)
        ``dp_v``, m; the identification position is ``p_r + dp_v`` (3.7).
    """
    f = np.ascontiguousarray(force, dtype=np.float64)
    if f.ndim != 2:
        raise ValueError("force must have shape (n_samples, n_dims)")
    return _vsf_kernel(f, float(K_v), float(B_v), float(sample_time))
