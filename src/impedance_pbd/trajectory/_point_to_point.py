"""Point-to-point references from step setpoints by the 4th-order filter (5.4)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm

from impedance_pbd.errors import InputError
from impedance_pbd.trajectory._reference import (
    ReferenceTrajectory,
    check_point,
    check_positive,
    check_time,
)

__all__ = ["point_to_point", "filter_state_matrices"]


def filter_state_matrices(omega_n: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """State-space form of ``G(s) = (omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2))^2``.

    Two cascaded second-order sections (docs/theory.md §5.1) with state
    ``(y1, y1d, y2, y2d)`` and input ``u``::

        y1dd = omega_n^2 (u - y1) - 2 zeta omega_n y1d
        y2dd = omega_n^2 (y1 - y2) - 2 zeta omega_n y2d

    Parameters
    ----------
    omega_n : float
        Natural frequency, rad/s.
    zeta : float
        Damping ratio.

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4,)
    """
    w2 = omega_n * omega_n
    d = 2.0 * zeta * omega_n
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-w2, -d, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [w2, 0.0, -w2, -d]])
    B = np.array([0.0, w2, 0.0, 0.0])
    return A, B


def _zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation over ``h`` for a constant input: ``x+ = Phi x + Gamma u``."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = B
    E = expm(aug * h)
    return E[:n, :n], E[:n, n]


def point_to_point(t: ArrayLike, step_times: ArrayLike, step_values: ArrayLike,
                   initial: ArrayLike, omega_n: float = 4.0,
                   zeta: float = 1.0) -> ReferenceTrajectory:
    """Smooth step setpoints with the 4th-order filter (5.4).

    The filter starts at rest at ``initial`` at ``t[0]``.  Its input is
    ``initial`` before the first step and ``step_values[j]`` from
    ``step_times[j]`` on (steps at or before ``t[0]`` act from ``t[0]``).
    The filter is discretised exactly for this piecewise-constant input
    (matrix exponential of the state-space form, split at the step times),
    so the samples are the exact continuous response.  Velocity and
    acceleration are the filter's own states (docs/theory.md §5.1):
    ``xd = y2d``, ``xdd = omega_n^2 (y1 - y2) - 2 zeta omega_n y2d``.
    With ``zeta = 1`` this is four cascaded first-order lags with time
    constant ``1/omega_n``.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Uniformly spaced sample times, s.
    step_times : array_like, shape (n_steps,)
        Strictly increasing times of the setpoint steps, s.
    step_values : array_like, shape (n_steps, n_dims)
        Setpoint after each step (m or rad).  ``(n_steps,)`` is accepted
        when ``n_dims == 1``.
    initial : array_like, shape (n_dims,)
        Setpoint (and filter state) before the first step.
    omega_n : float, default 4.0
        Natural frequency, rad/s (Fig. 5.10 uses 4 rad/s).
    zeta : float, default 1.0
        Damping ratio (Fig. 5.10 uses 1).

    Returns
    -------
    ReferenceTrajectory
        ``position``, ``velocity``, ``acceleration`` of shape
        ``(n_samples, n_dims)``.

    Raises
    ------
    InputError
        On non-uniform or non-increasing ``t``, inconsistent shapes,
        non-finite values or non-positive ``omega_n``/``zeta``.
    """
    t = check_time(t, "t", uniform=True)
    omega_n = check_positive(omega_n, "omega_n")
    zeta = check_positive(zeta, "zeta")
    initial = check_point(initial, "initial")
    d = initial.shape[0]
    step_times = np.atleast_1d(np.asarray(step_times, dtype=np.float64))
    step_values = np.asarray(step_values, dtype=np.float64)
    if step_times.ndim != 1:
        raise InputError(f"step_times: expected shape (n_steps,), got {step_times.shape}")
    m = step_times.shape[0]
    if step_values.ndim == 1 and d == 1 and step_values.shape[0] == m:
        step_values = step_values.reshape(m, 1)
    if step_values.shape != (m, d):
        raise InputError(f"step_values: expected shape ({m}, {d}) (n_steps, n_dims), got "
                         f"{step_values.shape}")
    if not (np.all(np.isfinite(step_times)) and np.all(np.isfinite(step_values))):
        raise InputError("step_times/step_values: expected finite values")
    if m > 1 and np.any(np.diff(step_times) <= 0.0):
        raise InputError(f"step_times: expected strictly increasing times, got "
                         f"{step_times.tolist()}")

    A, B = filter_state_matrices(omega_n, zeta)
    n = t.shape[0]
    dt = (t[-1] - t[0]) / (n - 1) if n > 1 else 0.0
    cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def step(state, u, h):
        if h <= 0.0:
            return state
        if h not in cache:
            cache[h] = _zoh(A, B, h)
        Phi, Gam = cache[h]
        return Phi @ state + np.outer(Gam, u)

    inputs = np.vstack([initial[None, :], step_values])  # inputs[j + 1] acts from step_times[j]
    state = np.zeros((4, d))
    state[0] = initial
    state[2] = initial
    states = np.empty((n, 4, d))
    states[0] = state
    j = int(np.searchsorted(step_times, t[0], side="right"))  # steps already active at t[0]
    for k in range(n - 1):
        u = inputs[j]
        # steps strictly inside (t_k, t_k + dt): split the interval there
        elapsed = 0.0
        while j < m and step_times[j] < t[k + 1]:
            h = step_times[j] - t[k] - elapsed
            state = step(state, u, h)
            elapsed += h
            j += 1
            u = inputs[j]
        state = step(state, u, dt - elapsed if elapsed > 0.0 else dt)
        # a step exactly at t_{k+1} acts from the next interval on
        while j < m and step_times[j] <= t[k + 1]:
            j += 1
        states[k + 1] = state

    y1, y2, y2d = states[:, 0], states[:, 2], states[:, 3]
    acc = omega_n * omega_n * (y1 - y2) - 2.0 * zeta * omega_n * y2d  # docs/theory.md §5.1
    return ReferenceTrajectory(t=t, position=y2, velocity=y2d, acceleration=acc)
