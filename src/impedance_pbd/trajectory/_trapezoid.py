"""Trapezoidal velocity profiles (docs/theory.md §5.2, the joint-space moves of Fig. 6.16)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from impedance_pbd.errors import InputError
from impedance_pbd.trajectory._reference import (
    ReferenceTrajectory,
    check_point,
    check_positive,
    check_time,
)

__all__ = ["trapezoid", "trapezoid_duration", "trapezoid_waypoints"]


def trapezoid_duration(distance: float, v_max: float, a_max: float) -> float:
    """Moving time of the standard trapezoidal (or triangular) profile, s.

    ``t_f = D/v + v/a`` when ``D >= v^2/a`` (the cruise speed ``v`` is
    reached), otherwise ``t_f = 2 sqrt(D/a)`` (triangular, docs/theory.md §5.2).

    Parameters
    ----------
    distance : float
        Path length ``D >= 0`` (m or rad).
    v_max, a_max : float
        Speed and acceleration limits (> 0).
    """
    D = float(distance)
    if not (math.isfinite(D) and D >= 0.0):
        raise InputError(f"distance: expected a finite number >= 0, got {distance!r}")
    v = check_positive(v_max, "v_max")
    a = check_positive(a_max, "a_max")
    if D >= v * v / a:
        return D / v + v / a
    return 2.0 * math.sqrt(D / a)


def _path_profile(tau: np.ndarray, D: float, v: float, a: float):
    """s(tau), sd, sdd of the scalar profile on [0, t_f]; held outside."""
    if D >= v * v / a:
        t_a = v / a
        t_f = D / v + v / a
        v_peak = v
    else:
        t_a = math.sqrt(D / a)
        t_f = 2.0 * t_a
        v_peak = a * t_a
    s = np.zeros_like(tau)
    sd = np.zeros_like(tau)
    sdd = np.zeros_like(tau)
    accel = (tau >= 0.0) & (tau < t_a)
    cruise = (tau >= t_a) & (tau < t_f - t_a)
    decel = (tau >= t_f - t_a) & (tau < t_f)
    done = tau >= t_f
    s[accel] = 0.5 * a * tau[accel] ** 2
    sd[accel] = a * tau[accel]
    sdd[accel] = a
    s[cruise] = 0.5 * a * t_a * t_a + v_peak * (tau[cruise] - t_a)
    sd[cruise] = v_peak
    rem = t_f - tau[decel]
    s[decel] = D - 0.5 * a * rem ** 2
    sd[decel] = a * rem
    sdd[decel] = -a
    s[done] = D
    return s, sd, sdd


def _limits(value, name: str, d: int) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(d, float(arr))
    if arr.shape != (d,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise InputError(f"{name}: expected a positive number or {d} positive numbers, got "
                         f"{np.asarray(value).tolist()}")
    return arr


def trapezoid(t: ArrayLike, start: ArrayLike, goal: ArrayLike, v_max: ArrayLike,
              a_max: ArrayLike, t_start: float = 0.0) -> ReferenceTrajectory:
    """Straight-line move with a trapezoidal velocity profile.

    The path parameter follows the standard profile (constant acceleration,
    cruise, constant deceleration; triangular when the move is too short to
    reach the cruise speed, docs/theory.md §5.2).  All coordinates move together along
    the straight line from ``start`` to ``goal``, starting at ``t_start``
    and arriving after :func:`trapezoid_duration`.  The position is
    ``start`` before and ``goal`` after the move.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Strictly increasing sample times, s (need not be uniform).
    start, goal : array_like, shape (n_dims,)
        End points (m or rad).
    v_max, a_max : float or array_like, shape (n_dims,)
        Speed and acceleration limits.  A scalar bounds the speed along the
        path; per-coordinate limits bound each coordinate, the path limit
        being the largest that respects all of them.
    t_start : float
        Start time of the move, s.

    Returns
    -------
    ReferenceTrajectory
        Arrays of shape ``(n_samples, n_dims)``.
    """
    t = check_time(t, "t")
    start = check_point(start, "start")
    goal = check_point(goal, "goal", size=start.shape[0])
    t_start = float(t_start)
    if not math.isfinite(t_start):
        raise InputError(f"t_start: expected a finite time, got {t_start!r}")
    n, d = t.shape[0], start.shape[0]
    D, u, v, a = _path_limits(goal - start, v_max, a_max)
    if D == 0.0:
        zeros = np.zeros((n, d))
        return ReferenceTrajectory(t=t, position=np.tile(start, (n, 1)), velocity=zeros,
                                   acceleration=zeros)
    s, sd, sdd = _path_profile(t - t_start, D, v, a)
    position = start + s[:, None] * u
    position[t - t_start >= trapezoid_duration(D, v, a)] = goal  # exactly the goal on arrival
    return ReferenceTrajectory(t=t, position=position, velocity=sd[:, None] * u,
                               acceleration=sdd[:, None] * u)


def trapezoid_waypoints(t: ArrayLike, waypoints: ArrayLike, v_max: ArrayLike, a_max: ArrayLike,
                        t_start: float = 0.0,
                        dwell: float = 0.0) -> ReferenceTrajectory:
    """Chain trapezoidal moves through waypoints (e.g. back-and-forth moves, Fig. 6.16).

    Move ``i`` goes from ``waypoints[i]`` to ``waypoints[i + 1]`` as in
    :func:`trapezoid`; it starts ``dwell`` seconds after move ``i - 1`` has
    arrived (the first at ``t_start``).

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Strictly increasing sample times, s.
    waypoints : array_like, shape (n_waypoints, n_dims)
        Points visited in order (``n_waypoints >= 1``).
    v_max, a_max : float or array_like, shape (n_dims,)
        Limits as in :func:`trapezoid`.
    t_start : float
        Start of the first move, s.
    dwell : float
        Rest between consecutive moves, s (>= 0).

    Returns
    -------
    ReferenceTrajectory
        Arrays of shape ``(n_samples, n_dims)``.
    """
    t = check_time(t, "t")
    W = np.asarray(waypoints, dtype=np.float64)
    if W.ndim != 2 or W.shape[0] < 1:
        raise InputError(f"waypoints: expected shape (n_waypoints, n_dims), got {W.shape}")
    if not np.all(np.isfinite(W)):
        raise InputError("waypoints: expected finite values")
    dwell = float(dwell)
    if not (math.isfinite(dwell) and dwell >= 0.0):
        raise InputError(f"dwell: expected a finite number >= 0 (s), got {dwell!r}")
    n, d = t.shape[0], W.shape[1]
    position = np.tile(W[0], (n, 1))
    velocity = np.zeros((n, d))
    acceleration = np.zeros((n, d))
    t0 = float(t_start)
    for i in range(W.shape[0] - 1):
        move = trapezoid(t, W[i], W[i + 1], v_max, a_max, t_start=t0)
        # moves do not overlap in time, so their displacements add up
        position += move.position - W[i]
        velocity += move.velocity
        acceleration += move.acceleration
        t0 += _move_time(W[i], W[i + 1], v_max, a_max) + dwell
    return ReferenceTrajectory(t=t, position=position, velocity=velocity,
                               acceleration=acceleration)


def _move_time(start, goal, v_max, a_max) -> float:
    """Duration of :func:`trapezoid` between two points (same limit rules)."""
    D, _, v, a = _path_limits(np.asarray(goal) - np.asarray(start), v_max, a_max)
    return 0.0 if D == 0.0 else trapezoid_duration(D, v, a)


def _path_limits(delta: np.ndarray, v_max, a_max):
    """Path length D, unit direction u and the path speed/acceleration limits."""
    d = delta.shape[0]
    v_lim = _limits(v_max, "v_max", d)
    a_lim = _limits(a_max, "a_max", d)
    D = float(np.linalg.norm(delta))
    if D == 0.0:
        return 0.0, np.zeros(d), float(v_lim[0]), float(a_lim[0])
    u = delta / D
    if np.ndim(v_max) == 0 and np.ndim(a_max) == 0:
        return D, u, float(v_lim[0]), float(a_lim[0])  # limits along the path
    moving = np.abs(u) > 0.0
    v = float(np.min(v_lim[moving] / np.abs(u[moving])))
    a = float(np.min(a_lim[moving] / np.abs(u[moving])))
    return D, u, v, a
