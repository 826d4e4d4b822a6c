"""Axis names, unit vectors and the directional matrix: the one home of each.

``directional_matrix(n, a, b) = a n n^T + b (I - n n^T)`` is the stiffness
design (F.3) ``K_x = k_f n n^T + k_p (I - n n^T)`` and the damping built the
same way; every layer calls this one function.
"""

from __future__ import annotations

import math

import numpy as np

from impedance_pbd.errors import InputError

__all__ = ["AXIS_NAMES", "unit_vector", "directional_matrix"]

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
