"""Numerical differentiation (docs/theory.md §5.3)."""

from __future__ import annotations

import numpy as np

from impedance_pbd.errors import InputError

__all__ = ["moving_average_velocity", "derivative"]


def moving_average_velocity(q: np.ndarray, sample_time: float, n: int = 10) -> np.ndarray:
    """Velocity as the mean of the last ``n`` backward differences (6.2).

    ``v(j) = (q(j) - q(j-n)) / (n dT)``; the first ``n`` samples use the
    available history (``q(0)`` is held before the start).

    Parameters
    ----------
    q : array, shape (n_samples,) or (n_samples, n_dims)
        Positions (rad or m).
    sample_time : float
        dT, s.
    n : int
        Window (10 in the thesis).

    Returns
    -------
    array, same shape as ``q``: velocity (rad/s or m/s).
    """
    q = np.asarray(q, dtype=float)
    if n < 1:
        raise InputError(f"velocity window n must be >= 1, got {n}")
    if sample_time <= 0:
        raise InputError(f"sample time must be > 0, got {sample_time}")
    past = np.concatenate([np.repeat(q[:1], n, axis=0), q[:-n]], axis=0)
    return (q - past) / (n * sample_time)


def derivative(x: np.ndarray, sample_time: float) -> np.ndarray:
    """Central-difference derivative along axis 0 (one-sided at the ends).

    Parameters
    ----------
    x : array, shape (n_samples, ...)
    sample_time : float, s

    Returns
    -------
    array, same shape as ``x``
    """
    x = np.asarray(x, dtype=float)
    if x.shape[0] < 2:
        raise InputError("need at least 2 samples to differentiate")
    return np.gradient(x, sample_time, axis=0)
