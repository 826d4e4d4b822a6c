"""A virtual human hand for simulated kinesthetic demonstrations.

The hand's path is a chain of minimum-jerk point-to-point moves (the classic
model of human reaching, Flash & Hogan 1985) through waypoints, with a seeded
random variation of each move's duration (speed variation) and a small
physiological tremor (8-12 Hz, a fraction of a millimetre).  The hand pulls the
end-effector toward this path through a spring-damper; the simulator applies
that force to the arm in zero-gravity mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_pbd.defaults import SAMPLE_TIME
from impedance_pbd.errors import InputError

__all__ = ["HandPath", "minimum_jerk", "human_path"]


@dataclass(frozen=True)
class HandPath:
    """A sampled hand path.

    Attributes
    ----------
    t : array, shape (n,), s
    position : array, shape (n, 3), m
    velocity : array, shape (n, 3), m/s
    waypoint_times : array, shape (m,), s
        Instants at which each waypoint is reached (after speed variation).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    waypoint_times: np.ndarray


def minimum_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk blend ``10 s^3 - 15 s^4 + 6 s^5`` and its derivative d/ds.

    Parameters
    ----------
    s : array
        Normalised time in [0, 1] (clipped).

    Returns
    -------
    (blend, dblend_ds) : arrays like ``s``
    """
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2), 30 * s**2 * (1 - s) ** 2


def human_path(
    waypoints: np.ndarray,
    durations: np.ndarray,
    sample_time: float = SAMPLE_TIME,
    hold_start: float = 0.5,
    hold_end: float = 0.5,
    speed_variation: float = 0.1,
    tremor_amplitude: float = 2e-4,
    seed: int = 0,
) -> HandPath:
    """Sample a human-like path through ``waypoints``.

    Parameters
    ----------
    waypoints : array, shape (m, 3)
        Points the hand moves through, m; the first is the start.
    durations : array, shape (m - 1,)
        Nominal duration of each move, s.
    sample_time : float
        Output sampling period, s.
    hold_start, hold_end : float
        Rest before the first and after the last move, s.
    speed_variation : float
        Relative standard deviation of each move's duration (>= 0).
    tremor_amplitude : float
        Amplitude of the tremor, m (a sum of three sines in 8-12 Hz with
        seeded phases; 0 disables it).  The tremor fades in and out over the
        holds so the path starts and ends at rest.
    seed : int
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    HandPath
    """
    wp = np.asarray(waypoints, dtype=float)
    du = np.asarray(durations, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] < 2:
        raise InputError(f"waypoints must have shape (m >= 2, 3), got {wp.shape}")
    if du.shape != (wp.shape[0] - 1,) or np.any(du <= 0):
        raise InputError("durations must be m - 1 positive values (s)")
    if speed_variation < 0 or tremor_amplitude < 0 or sample_time <= 0:
        raise InputError("speed_variation, tremor_amplitude must be >= 0, sample_time > 0")
    rng = np.random.default_rng(seed)
    scale = np.clip(1.0 + speed_variation * rng.standard_normal(du.shape), 0.5, 1.5)
    du = du * scale
    t_wp = hold_start + np.concatenate([[0.0], np.cumsum(du)])
    t_end = t_wp[-1] + hold_end
    n = int(round(t_end / sample_time)) + 1
    t = np.arange(n) * sample_time
    pos = np.repeat(wp[:1], n, axis=0)
    vel = np.zeros((n, 3))
    for i in range(len(du)):
        s = (t - t_wp[i]) / du[i]
        b, db = minimum_jerk(s)
        inside = (s > 0) & (s < 1)
        pos += b[:, None] * (wp[i + 1] - wp[i])
        vel += np.where(inside, db, 0.0)[:, None] * (wp[i + 1] - wp[i]) / du[i]
    if tremor_amplitude > 0:
        rise = t / max(hold_start, 1e-9)
        fall = (t_end - t) / max(hold_end, 1e-9)
        env = np.clip(np.minimum(rise, fall), 0.0, 1.0)
        denv = np.where(env < 1.0, np.where(rise < fall, 1.0 / max(hold_start, 1e-9),
                                            -1.0 / max(hold_end, 1e-9)), 0.0)
        freqs = rng.uniform(8.0, 12.0, size=3)
        for axis in range(3):
            phases = rng.uniform(0, 2 * np.pi, size=3)
            w = 2 * np.pi * freqs
            sig = np.sin(np.outer(t, w) + phases).sum(axis=1) / 3.0
            dsig = (np.cos(np.outer(t, w) + phases) * w).sum(axis=1) / 3.0
            pos[:, axis] += tremor_amplitude * env * sig
            vel[:, axis] += tremor_amplitude * (env * dsig + denv * sig)
    return HandPath(t=t, position=pos, velocity=vel, waypoint_times=t_wp)
