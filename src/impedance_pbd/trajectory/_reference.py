"""The reference-trajectory result type and shared input checks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_pbd.errors import InputError

__all__ = ["ReferenceTrajectory"]


@dataclass(frozen=True, eq=False)
class ReferenceTrajectory:
    """A sampled reference: position and its first two time derivatives.

    Attributes
    ----------
    t : ndarray, shape (n_samples,)
        Sample times, s, strictly increasing.
    position : ndarray, shape (n_samples, n_dims)
        Reference position (m or rad, as the input was).
    velocity : ndarray, shape (n_samples, n_dims)
        Its time derivative (m/s or rad/s).
    acceleration : ndarray, shape (n_samples, n_dims)
        Second time derivative (m/s^2 or rad/s^2).

    The arrays are stored as read-only float64 copies.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def __post_init__(self) -> None:
        t = _read_only(self.t, "ReferenceTrajectory.t")
        if t.ndim != 1:
            raise InputError(f"ReferenceTrajectory.t: expected shape (n_samples,), got {t.shape}")
        object.__setattr__(self, "t", t)
        shape = None
        for name in ("position", "velocity", "acceleration"):
            arr = _read_only(getattr(self, name), f"ReferenceTrajectory.{name}")
            if arr.ndim != 2 or arr.shape[0] != t.shape[0]:
                raise InputError(f"ReferenceTrajectory.{name}: expected shape "
                                 f"({t.shape[0]}, n_dims), got {arr.shape}")
            if shape is not None and arr.shape != shape:
                raise InputError(f"ReferenceTrajectory.{name}: expected shape {shape} like "
                                 f"position, got {arr.shape}")
            shape = arr.shape
            object.__setattr__(self, name, arr)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def n_dims(self) -> int:
        """Number of coordinates."""
        return int(self.position.shape[1])


def _read_only(value, name: str) -> np.ndarray:
    arr = np.array(value, dtype=np.float64)  # a copy
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected finite values")
    arr.flags.writeable = False
    return arr


def check_time(t, name: str = "t", uniform: bool = False) -> np.ndarray:
    """Validate a time vector: 1-D, finite, strictly increasing, optionally uniform.

    Returns
    -------
    ndarray, shape (n_samples,)
    """
    arr = np.asarray(t, dtype=np.float64)
    if arr.ndim != 1 or arr.shape[0] < 1:
        raise InputError(f"{name}: expected a non-empty 1-D array of times (s), got shape "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected finite times")
    if arr.shape[0] > 1:
        dt = np.diff(arr)
        if np.any(dt <= 0.0):
            k = int(np.argmax(dt <= 0.0))
            raise InputError(f"{name}: expected strictly increasing times, got t[{k}] = "
                             f"{arr[k]!r} followed by {arr[k + 1]!r}")
        if uniform:
            step = (arr[-1] - arr[0]) / (arr.shape[0] - 1)
            dev = float(np.max(np.abs(dt - step)))
            if dev > 1e-6 * step:
                raise InputError(f"{name}: expected uniform sampling, got steps deviating by "
                                 f"{dev:.3g} s from the mean step {step:.6g} s")
    return arr


def check_positive(value, name: str) -> float:
    """A finite positive scalar."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a positive number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0.0):
        raise InputError(f"{name}: expected a positive number, got {value!r}")
    return v


def check_point(value, name: str, size: int | None = None) -> np.ndarray:
    """A finite 1-D vector (of ``size`` entries if given)."""
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "(n_dims,)"
        raise InputError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected finite values, got {arr.tolist()}")
    return arr
