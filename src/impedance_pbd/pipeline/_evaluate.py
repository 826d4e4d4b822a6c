"""Evaluation of a replay against its demonstration (thesis section 6.3.2).

All metrics are computed from plain arrays, so they apply to a simulated
replay and to a replay recorded on a real robot alike.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd.errors import InputError

__all__ = ["ErrorStats", "ImpactStats", "ReplayEvaluation", "evaluate_replay", "error_stats",
           "impact_stats", "count_contact_losses", "surface_cross_check", "replay_cross_checks",
           "SURFACE_TOLERANCE", "NORMAL_TOLERANCE_DEG"]

#: Distance along the normal between the plan's contact surface and the scenario's
#: beyond which ``replay`` warns, m.
SURFACE_TOLERANCE = 0.01
#: Angle between the plan's contact normal and the scenario's beyond which it warns, deg.
NORMAL_TOLERANCE_DEG = 10.0


@dataclass(frozen=True)
class ErrorStats:
    """Maximum, RMS and steady-state (mean over the steady window) of |error|."""

    max: float
    rms: float
    steady: float


@dataclass(frozen=True)
class ImpactStats:
    """The first force peak after contact is gained.

    Attributes
    ----------
    time : float
        Instant of the peak, s (NaN without contact).
    peak : float
        Peak normal force, N.
    duration : float
        Time the force stays above half-way between the steady force and the
        peak (its full width at half height above the steady level), s.
    steady : float
        Median normal force over the steady window, N.
    """

    time: float
    peak: float
    duration: float
    steady: float


@dataclass(frozen=True)
class ReplayEvaluation:
    """Everything the report and ``summary.json`` say about one replay."""

    position_error: ErrorStats  # m, along the unconstrained directions
    force_error: ErrorStats  # N, along the constrained direction
    impact: ImpactStats
    contact_losses: int
    contact_gained: float  # s, NaN if never
    mean_force_demo: float  # N, steady window
    mean_force_replay: float  # N, steady window

    def to_dict(self) -> dict:
        return asdict(self)


def _rows_dot(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for ``a`` of shape (n, 3), summed in a fixed order.

    Element-wise products and sums give the same bits whatever the memory
    alignment of ``a`` (a BLAS matrix-vector product need not: its vector
    kernels peel unaligned rows), so a replay evaluated in another process --
    a sweep's worker -- gives the same figures bit for bit.
    """
    return a[:, 0] * v[0] + a[:, 1] * v[1] + a[:, 2] * v[2]


def _rows_times(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``a @ m`` for ``a`` (n, 3) and ``m`` (3, 3), as :func:`_rows_dot` per column."""
    return np.column_stack([_rows_dot(a, m[:, j]) for j in range(3)])


def error_stats(err: np.ndarray, steady: np.ndarray) -> ErrorStats:
    """Statistics of an error signal.

    Parameters
    ----------
    err : array, shape (n,) or (n, d)
        Error samples; vectors are reduced to their Euclidean norm.
    steady : array of bool, shape (n,)
        Samples of the steady window.
    """
    e = np.asarray(err, dtype=float)
    if e.ndim == 2:
        e = np.linalg.norm(e, axis=1)
    e = np.abs(e)
    if e.size == 0:
        return ErrorStats(float("nan"), float("nan"), float("nan"))
    st = float(np.mean(e[steady])) if np.any(steady) else float("nan")
    return ErrorStats(float(e.max()), float(np.sqrt(np.mean(e**2))), st)


def count_contact_losses(normal_force: np.ndarray, f_high: float = D.HYSTERESIS_HIGH,
                         f_low: float = D.HYSTERESIS_LOW) -> int:
    """Number of times established contact was lost and regained (chattering).

    Contact is established when the normal force exceeds ``f_high`` and lost
    when it falls to ``f_low`` or below -- the force hysteresis of the
    contact-transition control (thesis Fig. 4.4).  A loss counts when contact is
    established again afterwards, so the final release does not count, nor
    does a light touch that never reached ``f_high``.

    Parameters
    ----------
    normal_force : array, shape (n,)
        Normal force pushed into the surface over the constrained phase, N.
    f_high, f_low : float
        Hysteresis thresholds, N.
    """
    f = np.asarray(normal_force, dtype=float)
    on = False
    losses = 0
    lost = False
    for v in f:
        if not on and v > f_high:
            on = True
            if lost:
                losses += 1
                lost = False
        elif on and v <= f_low:
            on = False
            lost = True
    return losses


def impact_stats(t: np.ndarray, force_n: np.ndarray, steady: np.ndarray,
                 contact_threshold: float = D.FORCE_THRESHOLD) -> ImpactStats:
    """Peak impact force and its duration (see :class:`ImpactStats`).

    Parameters
    ----------
    t : array, shape (n,), s
    force_n : array, shape (n,)
        Normal force pushed into the surface, N (>= 0 in contact).
    steady : array of bool, shape (n,)
    contact_threshold : float
        Force that marks contact, N.
    """
    f = np.asarray(force_n, dtype=float)
    idx = np.flatnonzero(f > contact_threshold)
    steady_f = float(np.median(f[steady])) if np.any(steady) else 0.0
    if idx.size == 0:
        return ImpactStats(float("nan"), 0.0, 0.0, steady_f)
    i0 = idx[0]
    # the first peak: maximum within 0.3 s after contact
    win = (t >= t[i0]) & (t <= t[i0] + 0.3)
    ip = int(np.flatnonzero(win)[np.argmax(f[win])])
    peak = float(f[ip])
    half = steady_f + 0.5 * (peak - steady_f)
    lo = ip
    while lo > 0 and f[lo - 1] > half:
        lo -= 1
    hi = ip
    while hi < len(f) - 1 and f[hi + 1] > half:
        hi += 1
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    return ImpactStats(float(t[ip]), peak, float(t[hi] - t[lo]) + dt, steady_f)


def evaluate_replay(
    t: np.ndarray,
    position_demo: np.ndarray,
    force_demo: np.ndarray,
    position_replay: np.ndarray,
    force_replay: np.ndarray,
    normal: np.ndarray,
    contact_interval: tuple[float, float],
    controlled_axes: tuple[int, ...] = (0, 1, 2),
    settle: float = 1.0,
    contact_threshold: float = D.FORCE_THRESHOLD,
    f_high: float = D.HYSTERESIS_HIGH,
    f_low: float = D.HYSTERESIS_LOW,
) -> ReplayEvaluation:
    """Compare a replay with its demonstration on a common time base.

    Parameters
    ----------
    t : array, shape (n,), s
    position_demo, position_replay : array, shape (n, 3), m
    force_demo, force_replay : array, shape (n, 3)
        Force applied to the environment, N.
    normal : array, shape (3,)
        Outward unit normal of the (demonstrated) surface.
    contact_interval : (float, float)
        Start and end of the demonstrated constrained phase, s.
    controlled_axes : tuple of int
        Axes that count (the 2-DOF arms control two).
    settle : float
        Time after contact start (and before its end) excluded from the
        steady window, s.
    contact_threshold : float
        Force that marks first contact (impact statistics), N.
    f_high, f_low : float
        Hysteresis thresholds for counting contact losses, N.

    Returns
    -------
    ReplayEvaluation
        Position errors are taken along the unconstrained (tangent) directions
        during contact and along all controlled directions in free motion;
        force errors along the normal during contact.
    """
    t = np.asarray(t, float)
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    for name, a in (("position_demo", position_demo), ("force_demo", force_demo),
                    ("position_replay", position_replay), ("force_replay", force_replay)):
        if np.asarray(a).shape != (t.size, 3):
            raise InputError(f"{name} must have shape ({t.size}, 3), got {np.asarray(a).shape}")
    sel = np.zeros(3)
    sel[list(controlled_axes)] = 1.0
    t0, t1 = contact_interval
    contact = (t >= t0) & (t <= t1)
    steady = (t >= t0 + settle) & (t <= t1 - settle)
    P_t = np.eye(3) - np.outer(n, n)
    dx = (np.asarray(position_replay) - np.asarray(position_demo)) * sel
    dx = np.where(contact[:, None], _rows_times(dx, P_t.T), dx)
    # normal force pushed into the surface: the force on the environment along -n
    fn_demo = -_rows_dot(np.asarray(force_demo, float), n)
    fn_rep = -_rows_dot(np.asarray(force_replay, float), n)
    ferr = np.where(contact, fn_rep - fn_demo, 0.0)
    pos = error_stats(dx, steady)
    frc = error_stats(ferr[contact], steady[contact])
    # the impact of the constrained phase (not an earlier light touch)
    near = t >= t0 - 0.2
    imp = impact_stats(t[near], fn_rep[near], steady[near], contact_threshold)
    losses = count_contact_losses(fn_rep[contact], f_high, f_low)
    gained = float(t[np.argmax(fn_rep > contact_threshold)]) if np.any(
        fn_rep > contact_threshold) else float("nan")
    return ReplayEvaluation(
        position_error=pos, force_error=frc, impact=imp, contact_losses=losses,
        contact_gained=gained,
        mean_force_demo=float(np.mean(fn_demo[steady])) if steady.any() else float("nan"),
        mean_force_replay=float(np.mean(fn_rep[steady])) if steady.any() else float("nan"),
    )


def surface_cross_check(contacts: list[dict], point: np.ndarray, normal: np.ndarray,
                        tolerance: float = SURFACE_TOLERANCE,
                        angle_tolerance: float = NORMAL_TOLERANCE_DEG) -> list[str]:
    """Warnings where the log's contact surface is not the scenario's.

    Parameters
    ----------
    contacts : list of dict
        The plan's constrained phases (``start``, ``end`` in s, ``normal``,
        ``surface_point`` in m; :attr:`ReplayPlan.contacts`).
    point : array, shape (3,)
        A point of the scenario's surface, m.
    normal : array, shape (3,)
        Its outward normal.
    tolerance : float
        Largest distance along the scenario's normal, m.
    angle_tolerance : float
        Largest angle between the normals, deg.

    Returns
    -------
    list of str
        One line per constrained phase whose surface lies farther than
        ``tolerance`` from the scenario's plane or is tilted beyond
        ``angle_tolerance``, saying by how much.
    """
    p0 = np.asarray(point, dtype=float)
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    out = []
    for c in contacts:
        sp = c.get("surface_point")
        nc = c.get("normal")
        if sp is None or nc is None:
            continue
        sp = np.asarray(sp, dtype=float)
        nc = np.asarray(nc, dtype=float)
        dist = float((sp - p0) @ n)
        ang = float(np.degrees(np.arccos(np.clip(abs(nc @ n) / np.linalg.norm(nc), 0.0, 1.0))))
        span = f"{float(c['start']):.3f}-{float(c['end']):.3f} s"
        if abs(dist) > tolerance:
            side = "above" if dist > 0 else "below"
            out.append(f"the log's contact surface ({span}, at {np.round(sp, 4).tolist()} m) "
                       f"lies {abs(dist):.3g} m {side} the scenario's surface ([environment] "
                       f"point {np.round(p0, 4).tolist()}, normal {np.round(n, 4).tolist()}): "
                       f"the replay runs on a surface the demonstration did not touch")
        if ang > angle_tolerance:
            out.append(f"the log's contact normal ({span}, {np.round(nc, 3).tolist()}) is "
                       f"{ang:.3g} deg from the scenario's surface normal "
                       f"{np.round(n, 3).tolist()}")
    return out


def replay_cross_checks(plan, replays: list) -> tuple[list, list[str]]:
    """Warnings that make a replay that missed its task loud; meaningless predictions removed.

    Parameters
    ----------
    plan : ReplayPlan
        The replayed plan (its ``phase`` and ``contacts``).
    replays : list of ReplayOutcome
        Each with ``perturbation.name``, ``evaluation`` and ``predicted_force``.

    Returns
    -------
    (list of ReplayOutcome, list of str)
        The replays, with ``predicted_force`` set to ``None`` where the (6.7)
        prediction means nothing, and one warning line for each replay that
        never gained contact although the plan has a constrained phase, and
        for each meaningless prediction (the replay never touched the surface,
        or the setpoints do not reach into it so (6.7) predicts no force).
    """
    import dataclasses
    import math

    constrained = bool(np.any(np.asarray(plan.phase) == 1))
    spans = ", ".join(f"{float(c['start']):.3f}-{float(c['end']):.3f} s" for c in plan.contacts)
    out, warnings = [], []
    for r in replays:
        name = r.perturbation.name
        ev = r.evaluation
        never = not math.isfinite(ev.contact_gained)
        if constrained and never:
            warnings.append(f"{name} surface: the replay never touched the surface although the "
                            f"plan has a constrained phase ({spans or 'phase 1'})")
        pf = r.predicted_force
        if pf is not None:
            why = None
            if never:
                why = "the replay never touched the surface"
            elif not pf > 0:
                why = "the plan's setpoints do not reach into this surface"
            elif not math.isfinite(ev.mean_force_replay):
                why = "the replay has no steady contact window to compare with"
            if why is not None:
                warnings.append(f"{name} surface: the (6.7) force prediction ({pf:.3g} N) is "
                                f"meaningless: {why}; reported as null")
                r = dataclasses.replace(r, predicted_force=None)
        out.append(r)
    return out, warnings
