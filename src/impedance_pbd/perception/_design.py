"""Contact geometry and controller design from the identified stiffness.

Contact normal by SVD of the stiffness block (F.2), surface location (the
point along the normal where the model force vanishes; the thesis's ``c/K``
check), stiffness along the normal and the environment's own stiffness with
the virtual finger's compliance removed, the controller stiffness (F.3) and
the replay setpoint (F.4).
"""

from __future__ import annotations

import math

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd._geometry import directional_matrix
from impedance_pbd.errors import InputError

__all__ = [
    "contact_normal",
    "orient_normal",
    "contact_directions",
    "normal_stiffness",
    "normal_stiffness_uncertainty",
    "environment_stiffness",
    "surface_point",
    "stiffness_design",
    "recursive_stiffness_design",
    "replay_setpoint",
    "embed_axes",
]


def contact_normal(K: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact normal from the SVD ``K = U Sigma V^T`` (F.2).

    Parameters
    ----------
    K : array, shape (d, d)
        Stiffness block in the ``Theta_I`` layout (rows = position
        components), as recommended by docs/theory.md §2.10 (§8.8).

    Returns
    -------
    normal : ndarray, shape (d,)
        ``u_1``, the left singular vector of the largest singular value (the
        sign is arbitrary; see :func:`orient_normal`).
    singular_values : ndarray, shape (d,)
        ``sigma_1 >= ... >= sigma_d``, N/m.
    U : ndarray, shape (d, d)
        All left singular vectors (columns): normal, then tangent directions.
    """
    U, s, _ = np.linalg.svd(np.asarray(K, dtype=float))
    return U[:, 0].copy(), s, U


def orient_normal(normal: np.ndarray, mean_force: np.ndarray) -> np.ndarray:
    """Flip ``normal`` to the outward surface normal: ``normal . mean_force <= 0``.

    The identification force is applied *to* the environment, so it points
    into it, against the outward normal.
    """
    n = np.asarray(normal, dtype=float)
    return -n if float(n @ np.asarray(mean_force, dtype=float)) > 0.0 else n


def contact_directions(K_series: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SVD of a time series of stiffness blocks (Figs. F.25-F.26).

    Parameters
    ----------
    K_series : array, shape (m, d, d)
        Recursive stiffness estimates (``Theta_I`` layout); rows with NaN give
        NaN outputs.

    Returns
    -------
    U : ndarray, shape (m, d, d)
        Left singular vectors (columns).
    singular_values : ndarray, shape (m, d)
    angles : ndarray, shape (m, d)
        ``alpha_i = arccos(u_i . e_1)`` in degrees, ``e_1`` the first identified
        axis (the thesis plots the angle to the x axis).
    """
    K = np.asarray(K_series, dtype=float)
    m, d, _ = K.shape
    U = np.full((m, d, d), np.nan)
    s = np.full((m, d), np.nan)
    ok = np.all(np.isfinite(K.reshape(m, -1)), axis=1)
    if np.any(ok):
        u, sv, _ = np.linalg.svd(K[ok])
        U[ok] = u
        s[ok] = sv
    angles = np.degrees(np.arccos(np.clip(U[:, 0, :], -1.0, 1.0)))
    return U, s, angles


def normal_stiffness(K: np.ndarray, normal: np.ndarray) -> float:
    """Stiffness along the normal ``n^T K n``, N/m (apparent: environment + VSF)."""
    n = np.asarray(normal, dtype=float)
    return float(n @ np.asarray(K, dtype=float) @ n)


def normal_stiffness_uncertainty(
    normal: np.ndarray, S: np.ndarray, R_inv: np.ndarray, A: float
) -> float:
    """Half-width of ``n^T K n`` over the confidence ellipsoid (3.28)-(3.29).

    ``sqrt(A (n^T S n)(n^T [R^{-1}]_KK n))`` with ``[R^{-1}]_KK`` the stiffness
    block (rows and columns ``1..d``) of ``R^{-1}`` (the normal itself is
    taken as exact).

    Parameters
    ----------
    normal : array, shape (d,)
    S : array, shape (d, d)
        Residual matrix, N^2.
    R_inv : array, shape (1 + 3d, 1 + 3d)
    A : float
    """
    n = np.asarray(normal, dtype=float)
    d = len(n)
    rkk = np.asarray(R_inv)[1 : 1 + d, 1 : 1 + d]
    val = float(n @ np.asarray(S) @ n) * float(n @ rkk @ n)
    return math.sqrt(A * max(val, 0.0))


def environment_stiffness(
    apparent: float, uncertainty: float, K_v: float
) -> tuple[float, float, tuple[float, float]]:
    """Environment stiffness along the normal with the VSF compliance removed.

    The identified (apparent) stiffness is the series combination
    ``k_app = k_E K_v / (k_E + K_v)`` (Section 5.1), hence
    ``k_E = k_app K_v / (K_v - k_app)``, with the linearised uncertainty
    ``K_v^2 / (K_v - k_app)^2 * sigma_app``.  For a stiff surface ``k_app``
    approaches ``K_v`` and ``k_E`` is poorly determined: when
    ``k_app + sigma_app >= K_v`` the upper end of the interval and the
    uncertainty are infinite, and when ``k_app >= K_v`` so is ``k_E``.

    Parameters
    ----------
    apparent : float
        ``k_app``, N/m.
    uncertainty : float
        Half-width ``sigma_app``, N/m.
    K_v : float
        VSF stiffness, N/m.

    Returns
    -------
    k_E : float
        N/m (``inf`` when ``k_app >= K_v``).
    sigma_E : float
        N/m (``inf`` when the interval is unbounded).
    interval : (float, float)
        ``(k_E(k_app - sigma), k_E(k_app + sigma))``, clipped at 0 below and
        ``inf`` above.
    """

    def series_inverse(k: float) -> float:
        if k <= 0.0:
            return 0.0 if k == 0.0 else k * K_v / (K_v - k)
        return math.inf if k >= K_v else k * K_v / (K_v - k)

    k = float(apparent)
    sig = float(uncertainty)
    k_E = series_inverse(k)
    lo = max(0.0, series_inverse(k - sig)) if k - sig < K_v else math.inf
    hi = series_inverse(k + sig)
    if k >= K_v or k + sig >= K_v:
        sigma_E = math.inf
    else:
        sigma_E = K_v**2 / (K_v - k) ** 2 * sig
    return k_E, sigma_E, (lo, hi)


def surface_point(
    c: np.ndarray, K: np.ndarray, normal: np.ndarray, reference: np.ndarray
) -> tuple[np.ndarray, float]:
    """Point along the normal where the model force along the normal vanishes.

    The static model is ``f = c + K^T p`` (``K`` in ``Theta_I`` layout).  On the
    line ``p = reference + s n`` the normal force ``n . f`` is zero at
    ``s = -(n . c + reference^T K n) / (n^T K n)``.  At zero force the VSF is
    undeformed, so this is the undeformed surface.  For an axis-aligned
    normal and no cross terms it is ``-c_n / K_nn`` (the thesis's check).

    Parameters
    ----------
    c : array, shape (d,)
        Bias, N.
    K : array, shape (d, d)
        Stiffness block, N/m.
    normal : array, shape (d,)
    reference : array, shape (d,)
        A point on the line, e.g. the mean position of the segment, m.

    Returns
    -------
    point : ndarray, shape (d,)
        m.
    offset : float
        ``n . point``, the plane's signed distance from the origin, m.
    """
    n = np.asarray(normal, dtype=float)
    K = np.asarray(K, dtype=float)
    ref = np.asarray(reference, dtype=float)
    knn = float(n @ K @ n)
    if knn == 0.0:
        return np.full(len(n), np.nan), math.nan
    s = -(float(n @ np.asarray(c, dtype=float)) + float(ref @ K @ n)) / knn
    pt = ref + s * n
    return pt, float(n @ pt)


def embed_axes(values: np.ndarray, axes: tuple[int, ...], fill: np.ndarray | float = 0.0):
    """Put the identified components ``values`` (d,) into a 3-vector."""
    out = np.array(np.broadcast_to(np.asarray(fill, dtype=float), (3,)), dtype=float)
    out[list(axes)] = values
    return out


def stiffness_design(normal: np.ndarray, k_f: float = D.K_F, k_p: float = D.K_P) -> np.ndarray:
    """Controller stiffness ``K_x = k_f n n^T + k_p (I - n n^T)`` (F.3).

    Parameters
    ----------
    normal : array, shape (3,)
        Contact normal, base frame (normalised; only ``n n^T`` matters).
    k_f : float
        Stiffness along the constrained direction, N/m (thesis 200).
    k_p : float
        Stiffness along the unconstrained directions, N/m (thesis 2000).

    Returns
    -------
    ndarray, shape (3, 3)
        N/m.
    """
    for name, v in (("k_f", k_f), ("k_p", k_p)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{name}: expected a positive finite stiffness in N/m, got {v!r}")
    return directional_matrix(normal, k_f, k_p)


def recursive_stiffness_design(normals: np.ndarray, axes: tuple[int, ...], k_f: float = D.K_F,
                               k_p: float = D.K_P) -> np.ndarray:
    """``K_x`` (F.3) along a time series of normals (Fig. F.27).

    Parameters
    ----------
    normals : array, shape (m, d)
        Unit normals in the identified axes (e.g. the first left singular
        vector of each recursive ``K``); rows with NaN give NaN.
    axes : tuple of int
        The identified axes (``d`` of them).
    k_f, k_p : float
        N/m.

    Returns
    -------
    ndarray, shape (m, 3, 3)
        N/m.
    """
    u = np.asarray(normals, dtype=float)
    out = np.full((len(u), 3, 3), np.nan)
    ok = np.all(np.isfinite(u), axis=1)
    if not ok.any():
        return out
    stiffness_design(embed_axes(u[ok][0], tuple(axes), 0.0), k_f, k_p)  # checks k_f, k_p
    n = np.zeros((int(ok.sum()), 3))
    n[:, list(axes)] = u[ok]
    nrm = np.linalg.norm(n, axis=1)
    if not np.all(nrm > 0.0):
        raise InputError("normals: a finite row is zero (expected unit normals)")
    n /= nrm[:, None]
    P = n[:, :, None] * n[:, None, :]  # n n^T per sample, all at once (F.3)
    out[ok] = float(k_f) * P + float(k_p) * (np.eye(3) - P)
    return out


def replay_setpoint(
    x_demo: np.ndarray, f_demo: np.ndarray, normal: np.ndarray, k_f: float = D.K_F,
    weight: np.ndarray | None = None,
) -> np.ndarray:
    """Replay setpoint ``x_ref = x_demo + w n n^T F_demo / k_f`` (F.4).

    The one home of (F.4): the 2-D plans (:mod:`impedance_pbd.pipeline._design`)
    and the 3-D arm task both call it.

    Parameters
    ----------
    x_demo : array, shape (n_samples, d) or (d,)
        Demonstrated positions, m (``d`` = 2 or 3 axes).
    f_demo : array, same shape
        Demonstrated force applied to the environment, N (so the setpoint lies
        inside the object).
    normal : array, shape (d,)
        Unit contact normal.
    k_f : float
        Stiffness along the normal, N/m.
    weight : array, shape (n_samples,), optional
        Fade of the offset in [0, 1] (the plan's ramp in and out of a contact
        span, docs/theory.md §4); None applies it in full (the thesis's (F.4)).

    Returns
    -------
    ndarray, same shape as ``x_demo``
        m.
    """
    x = np.asarray(x_demo, dtype=float)
    f = np.asarray(f_demo, dtype=float)
    n = np.asarray(normal, dtype=float)
    if x.shape != f.shape or n.shape != (x.shape[-1],):
        raise InputError(
            f"x_demo, f_demo, normal: expected shapes (..., d), (..., d), (d,), got "
            f"{x.shape}, {f.shape} and {n.shape}"
        )
    if not (math.isfinite(k_f) and k_f > 0):
        raise InputError(f"k_f: expected a positive finite stiffness in N/m, got {k_f!r}")
    offset = f @ np.outer(n, n).T
    if weight is None:
        return x + offset / k_f
    w = np.asarray(weight, dtype=float)
    if w.shape != x.shape[:-1] or x.ndim != 2:
        raise InputError(f"weight: expected shape {x.shape[:-1]}, got {w.shape}")
    return x + w[:, None] * offset / k_f
