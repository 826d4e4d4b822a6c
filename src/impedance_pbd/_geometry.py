"""Axis names, unit vectors and the directional matrix: the one home of each.

``directional_matrix(n, a, b) = a n n^T + b (I - n n^T)`` is the stiffness
design (F.3) ``K_x = k_f n n^T + k_p (I - n n^T)`` and the damping built the
same way; every layer calls this one function.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from impedance_pbd.errors import InputError

__all__ = ["AXIS_NAMES", "unit_vector", "directional_matrix", "vectors3", "unit_vectors",
           "positive_stiffness", "psd_matrix"]

AXIS_NAMES = "xyz"


def unit_vector(v: np.ndarray, name: str = "normal") -> np.ndarray:
    """``v / |v|`` for a finite, non-zero 3-vector.

    Parameters
    ----------
    v : array, shape (3,)
    name : str
        Named in the error message.

    Returns
    -------
    ndarray, shape (3,)

    Raises
    ------
    InputError
        If ``v`` is not a finite non-zero 3-vector.
    """
    a = np.asarray(v, dtype=float)
    nrm = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if a.shape != (3,) or not np.all(np.isfinite(a)) or not nrm > 0.0:
        raise InputError(f"{name}: expected a finite non-zero 3-vector, got {a.tolist()!r}")
    return a / nrm


def vectors3(value: ArrayLike, name: str) -> np.ndarray:
    """``value`` as finite 3-vectors, shape (..., 3) (float64); ``name`` is named in the error.

    Raises
    ------
    InputError
        If the last axis is not of length 3 or a value is not finite.
    """
    v = np.asarray(value, dtype=np.float64)
    if v.ndim == 0 or v.shape[-1] != 3:
        raise InputError(f"{name}: expected shape (..., 3), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{name}: expected finite values")
    return v


def unit_vectors(normal: ArrayLike, name: str = "normal") -> np.ndarray:
    """Finite, non-zero 3-vectors normalised along the last axis, shape (..., 3).

    Raises
    ------
    InputError
        As :func:`vectors3`, or if a vector's norm is below 1e-12.
    """
    n = vectors3(normal, name)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise InputError(f"{name}: expected non-zero vectors")
    return n / norm


def positive_stiffness(value: ArrayLike, name: str, allow_inf: bool) -> np.ndarray:
    """``value`` as positive stiffness values, N/m (float64; ``inf`` only with ``allow_inf``).

    Raises
    ------
    InputError
        If a value is not positive, or not finite where ``allow_inf`` is false.
    """
    k = np.asarray(value, dtype=np.float64)
    ok = (k > 0.0) & (np.isfinite(k) | (allow_inf & np.isposinf(k)))
    if not np.all(ok):
        raise InputError(f"{name}: expected positive stiffness values (N/m), got "
                         f"{np.asarray(value).tolist()}")
    return k


def directional_matrix(normal: np.ndarray, along: float, across: float) -> np.ndarray:
    """``along n n^T + across (I - n n^T)``, shape (3, 3) (F.3).

    Parameters
    ----------
    normal : array, shape (3,)
        Direction ``n`` (normalised here).
    along, across : float
        Value along ``n`` and across it (N/m for a stiffness, N s/m for a
        damping); finite and non-negative.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    n = unit_vector(normal)
    for nm, v in (("along", along), ("across", across)):
        if not (isinstance(v, int | float | np.floating) and math.isfinite(v) and v >= 0):
            raise InputError(f"{nm}: expected a finite non-negative value, got {v!r}")
    P = np.outer(n, n)
    return float(along) * P + float(across) * (np.eye(3) - P)


def psd_matrix(name: str, value: ArrayLike, n: int) -> np.ndarray:
    """A gain matrix from a scalar (isotropic), ``n`` diagonal values or an n x n matrix.

    Parameters
    ----------
    name : str
        What ``value`` is, for the error message.
    value : float, array of shape (n,) or (n, n)
        The gain (e.g. N/m or N s/m).
    n : int
        Size of the matrix.

    Returns
    -------
    ndarray, shape (n, n)
        The symmetric positive semidefinite matrix (symmetrised to round-off).

    Raises
    ------
    InputError
        For another shape, non-finite values, an asymmetric matrix or a
        negative eigenvalue (beyond round-off).
    """
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = a * np.eye(n)
    elif a.shape == (n,):
        a = np.diag(a)
    if a.shape != (n, n):
        raise InputError(f"{name}: expected a number, {n} numbers or a {n}x{n} matrix, "
                         f"got shape {np.shape(value)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite values, got {value!r}")
    if not np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * max(1.0, float(np.abs(a).max()))):
        raise InputError(f"{name}: expected a symmetric matrix, got {a.tolist()}")
    a = 0.5 * (a + a.T)
    if np.linalg.eigvalsh(a).min() < -1e-9 * max(1.0, float(np.abs(a).max())):
        raise InputError(f"{name}: expected a positive semidefinite matrix, got {a.tolist()}")
    return a
