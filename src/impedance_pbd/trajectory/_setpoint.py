"""Setpoint design for constrained motion (6.5)-(6.9)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from impedance_pbd._geometry import positive_stiffness, unit_vectors, vectors3
from impedance_pbd.errors import InputError

__all__ = ["constrained_setpoint"]


def constrained_setpoint(x_des: ArrayLike, f_des: ArrayLike, normal: ArrayLike,
                         surface_point: ArrayLike, k_f: ArrayLike,
                         k_E: ArrayLike | None = None) -> np.ndarray:
    """Cartesian setpoint that gives a desired tangential position and normal force.

    Tangential directions: ``x_ref = x_des`` (6.6).  Normal direction: for a
    stiff environment (``k_E=None``, the ``k_E >> k_f`` approximation (6.8))
    ``x_ref = x_E + f/k_f`` (6.9); with ``k_E`` given, the exact inverse of
    the steady state (6.7)/(4.51), ``x_ref = x_E + f (k_E + k_f)/(k_E k_f)``.
    Here ``f`` is the force vector pushed into the environment, ``-f_des n``
    for the outward normal ``n``; combined::

        x_ref = (I - n n^T) x_des + n n^T x_E - n f_des / k

    with ``k = k_f`` or ``k = k_E k_f/(k_E + k_f)``.  Friction is neglected
    (the ``delta_eq`` term of (4.51)).

    Parameters
    ----------
    x_des : array_like, shape (..., 3)
        Desired position; only its tangential part is used, m.
    f_des : float or array_like, shape (...)
        Desired force magnitude pushed into the surface, N (positive into the
        environment).
    normal : array_like, shape (..., 3)
        Outward surface normal (pointing out of the environment, towards the
        robot); normalised here.
    surface_point : array_like, shape (..., 3)
        A point of the undeformed surface (the restitution point x_E), m.
    k_f : float or array_like, shape (...)
        Controller stiffness along the normal, N/m.
    k_E : float or array_like, shape (...), optional
        Environment stiffness, N/m; ``None`` uses the approximation (6.9).

    Returns
    -------
    ndarray, shape (..., 3)
        ``x_ref`` (the leading shape is the broadcast of the inputs').
    """
    x_des = vectors3(x_des, "x_des")
    x_E = vectors3(surface_point, "surface_point")
    n = unit_vectors(normal)
    f = np.asarray(f_des, dtype=np.float64)
    if not np.all(np.isfinite(f)):
        raise InputError("f_des: expected finite forces (N)")
    k_f = positive_stiffness(k_f, "k_f", allow_inf=False)
    if k_E is None:
        compliance = 1.0 / k_f  # (6.9)
    else:
        k_E = positive_stiffness(k_E, "k_E", allow_inf=True)
        compliance = 1.0 / k_f + 1.0 / k_E  # (k_E + k_f)/(k_E k_f), inverse of (6.7)
    try:
        lead = np.broadcast_shapes(x_des.shape[:-1], x_E.shape[:-1], n.shape[:-1], f.shape,
                                   np.shape(compliance))
    except ValueError:
        raise InputError("constrained_setpoint: input shapes do not broadcast: "
                         f"x_des {x_des.shape}, f_des {f.shape}, normal {n.shape}, "
                         f"surface_point {x_E.shape}, k_f/k_E {np.shape(compliance)}") from None
    tangential = x_des - np.sum(x_des * n, axis=-1, keepdims=True) * n  # (I - nn^T) x_des (6.6)
    normal_part = (np.sum(x_E * n, axis=-1) - f * compliance)[..., None] * n  # (6.9)
    return np.broadcast_to(tangential + normal_part, lead + (3,)).copy()
