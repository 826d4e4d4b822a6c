"""Design a replay plan from a demonstration and its identification (appendix F.3).

Per constrained segment: the contact normal ``n`` from the SVD of the batch
stiffness (F.2), the stiffness ``K_x = k_f n n^T + k_p (I - n n^T)`` (F.3) and
the setpoint ``x_ref = x_demo + n n^T F_demo / k_f`` (F.4), which lies inside
the surface so that the replay presses with the demonstrated force (6.8).
Free segments keep the demonstrated path with the free-motion gains.  As in
the thesis (docs/theory.md §5.4), positions are smoothed by a 2nd-order 20 Hz and forces
by a 1st-order 5 Hz Butterworth filter run forward and backward (filtfilt),
then everything is downsampled by 10.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd._geometry import directional_matrix
from impedance_pbd.defaults import IK_TOLERANCE
from impedance_pbd.errors import InputError
from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import Identification
from impedance_pbd.perception._design import replay_setpoint
from impedance_pbd.pipeline._plan import GainSet, ReplayPlan
from impedance_pbd.pipeline._task import DesignSpec, ReplaySpec
from impedance_pbd.signals import butter_lowpass, derivative, downsample

# directional_matrix lives in impedance_pbd._geometry and is re-exported here
_LOOKBACK = D.APPROACH_LOOKBACK

__all__ = ["smooth_demonstration", "design_plan", "plan_factor", "guard_plan",
           "directional_matrix", "contact_spans", "guarded_approach", "inertial_force"]


def _ramp(t: np.ndarray, ramp_in: float, ramp_out: float) -> np.ndarray:
    """Minimum-jerk fade-in/out weight over ``t`` (one span), 1 in the middle."""
    from impedance_pbd.pipeline._hand import minimum_jerk

    w = np.ones_like(t)
    if t.size < 2:
        return w
    if ramp_in > 0:
        w = np.minimum(w, minimum_jerk((t - t[0]) / ramp_in)[0])
    if ramp_out > 0:
        w = np.minimum(w, minimum_jerk((t[-1] - t) / ramp_out)[0])
    return w


def guard_plan(plan: ReplayPlan, design: DesignSpec) -> ReplayPlan:
    """:func:`guarded_approach` applied to a finished plan, at the plan's samples.

    For setpoints changed after :func:`design_plan` (the friction compensation's
    cross-plane lead, :func:`impedance_pbd.pipeline._friction.cross_plane_lead`),
    which would otherwise step into the surface past the guard.  Each contact
    record is guarded from ``defaults.APPROACH_LOOKBACK`` before its start (or
    the previous record's end) to its end, as :func:`design_plan` does.

    Parameters
    ----------
    plan : ReplayPlan
    design : DesignSpec
        Its ``approach_*`` settings (m/s, m, m, m/s; :func:`guarded_approach`);
        ``approach_speed <= 0`` leaves the plan.

    Returns
    -------
    ReplayPlan
    """
    speed = design.approach_speed
    if speed <= 0.0 or not plan.contacts:
        return plan
    t = np.asarray(plan.t, dtype=float)
    setpoint = np.array(plan.setpoint, dtype=float)
    velocity = np.array(plan.setpoint_velocity, dtype=float)
    previous_end = -np.inf
    for rec in plan.contacts:
        g0 = max(previous_end, rec["start"] - _LOOKBACK)
        gs = slice(int(np.searchsorted(t, g0, side="right")),
                   int(np.searchsorted(t, rec["end"], side="right")))
        setpoint[gs], velocity[gs] = guarded_approach(
            t[gs], setpoint[gs], velocity[gs], np.asarray(rec["normal"], dtype=float),
            np.asarray(rec["surface_point"], dtype=float), speed, design.approach_band,
            design.approach_depth, design.approach_catch_up)
        previous_end = rec["end"]
    return replace(plan, setpoint=setpoint, setpoint_velocity=velocity)


def guarded_approach(t: np.ndarray, setpoint: np.ndarray, velocity: np.ndarray,
                     normal: np.ndarray, surface_point: np.ndarray, speed: float,
                     band: float = D.APPROACH_BAND, depth: float = D.APPROACH_DEPTH,
                     catch_up: float = D.APPROACH_CATCH_UP) -> tuple[np.ndarray, np.ndarray]:
    """Cap the setpoint's normal approach speed near the identified surface (docs/theory.md §4.6).

    Beyond the thesis.  With ``d(t) = n^T (p_s - x_ref(t))`` the setpoint's depth
    below the identified surface (``n`` outward, ``p_s`` a point of it), the
    guarded depth follows ``d`` except that it grows by at most ``speed`` while
    it lies in the band ``-band <= d < depth`` and by at most ``catch_up`` below
    it, until it has caught up with ``d``; from then on it is ``d`` again.  It
    never exceeds ``d`` (the guard only slows the way in) and never acts above
    the band.  Inside the band the velocity reference's inward normal component
    is capped at ``speed`` too, so that the damping does not drive the tip at the
    demonstrated speed.  The tip then lands at about ``speed``: the impact
    excites the link's oscillation on the stiff surface (period about 20 ms) with
    a force amplitude of about ``v sqrt(k_E m)``, and landing slowly keeps its
    first trough above ``f_low`` (README, "Programming by demonstration").

    Parameters
    ----------
    t : array, shape (n,)
        Times, s (uniform).
    setpoint, velocity : array, shape (n, 3)
        Setpoint (m) and its velocity reference (m/s) over the samples to guard.
    normal : array, shape (3,)
        Outward unit normal of the identified surface.
    surface_point : array, shape (3,)
        A point of it, m.
    speed : float
        Largest normal approach speed within the band, m/s (> 0).
    band, depth : float
        Extent of the band above and below the identified surface, m.
    catch_up : float
        Largest normal speed of the way in below the band, m/s.

    Returns
    -------
    setpoint, velocity : arrays, shape (n, 3)
        Guarded copies.
    """
    if speed <= 0.0 or catch_up <= 0.0:
        raise InputError(f"approach_speed, approach_catch_up: expected numbers > 0, got "
                         f"{speed!r}, {catch_up!r}")
    nrm = np.asarray(normal, dtype=float)
    sp = np.array(setpoint, dtype=float)
    vel = np.array(velocity, dtype=float)
    if t.size < 2:
        return sp, vel
    dt = float(t[1] - t[0])
    d = (np.asarray(surface_point, dtype=float) - sp) @ nrm
    g = d.copy()
    for j in range(1, d.size):
        prev = g[j - 1]
        if prev < -band:
            continue  # above the band: the demonstrated approach
        in_band = prev < depth
        g[j] = min(d[j], prev + (speed if in_band else catch_up) * dt)
        if in_band:
            inward = -float(vel[j] @ nrm)
            if inward > speed:
                vel[j] += (inward - speed) * nrm
        if not in_band and g[j] >= d[j]:
            break  # past the band and caught up: the designed setpoint from here on
    sp += (d - g)[:, None] * nrm[None, :]
    return sp, vel


def inertial_force(robot: Any, t: np.ndarray, position: np.ndarray, axes: tuple[int, ...],
                   inertia_scaling: np.ndarray, cutoff_hz: float = D.INERTIAL_LEAD_HZ,
                   at: np.ndarray | None = None) -> np.ndarray:
    """The force the Cartesian law must add along its axes to move the arm as demonstrated.

    Beyond the thesis (docs/theory.md §4.6, "The inertial lead").  On the
    demonstrated path ``x(t)`` (its controlled coordinates; the third follows
    from the kinematics) the link dynamics (4.1) need the joint torques
    ``M(q) q_dd + C(q, q_d) q_d`` besides gravity, and the motor side with torque
    feedback (4.9) needs ``B_theta J_c^-1 x_dd_c`` that the replay's feed-forward
    ``B_theta theta_dd_ref`` of (4.24) lacks (the plan has no acceleration).
    The law (4.24) produces torques ``J_c^T F`` only, so it must supply

        ``F_in = J_c^-T [M(q) q_dd + C(q, q_d) q_d + B_theta J_c^-1 x_dd_c]``;

    along a contact normal the surface blocks the motion and takes this force out
    of the contact force instead: the replayed force dips where the tip
    accelerates along the surface (docs/theory.md §4.6).

    Parameters
    ----------
    robot : Robot
        A 2-joint arm (``mass_matrix``, ``velocity_product``, ``jacobian``).
    t : array, shape (n,)
        Uniform sample times, s.
    position : array, shape (n, 3)
        Demonstrated (smoothed) tip path, m.
    axes : tuple of int
        The two controlled axes.
    inertia_scaling : array, shape (2,)
        B_theta of the replay, kg m^2.
    cutoff_hz : float
        The path is low-passed first (2nd-order zero-phase Butterworth at this
        cut-off, Hz) so that the lead follows the intended motion, not the hand's
        8-12 Hz tremor, whose acceleration (``a (2 pi f)^2``: 0.8 m/s^2 for 0.2 mm
        at 10 Hz) is as large as the wipe's; 0 = no filter.
    at : array of int, optional
        Indices of the samples where the dynamics are evaluated (default all); the
        force is interpolated linearly in time between them (the plan keeps every
        ``factor``-th sample only).

    Returns
    -------
    ndarray, shape (n, 3)
        ``F_in`` on the controlled axes (0 on the other), N.
    """
    from impedance_pbd._geometry import AXIS_NAMES
    from impedance_pbd.pipeline._build import on_workspace
    from impedance_pbd.simulation import track_cartesian

    c = list(axes)
    if len(c) != 2:
        raise InputError(f"[design] inertial_lead: needs a 2-joint arm with two controlled "
                         f"axes, got axes {c}")
    x = np.asarray(position, dtype=float)
    dt = float(t[1] - t[0])
    if cutoff_hz > 0.0:
        x = butter_lowpass(x, cutoff_hz, 1.0 / dt, order=2, zero_phase=True)
    xd = derivative(x, dt)
    xdd = derivative(xd, dt)
    q0 = robot.inverse_kinematics(on_workspace(robot, x[0], axes, "demonstrated position"),
                                  branch=1, tol=IK_TOLERANCE)
    lr = track_cartesian(robot, x, xd, xdd, tuple(AXIS_NAMES[i] for i in axes), q0)
    b = np.asarray(inertia_scaling, dtype=float)
    idx = np.arange(x.shape[0]) if at is None else np.asarray(at, dtype=int)
    f = np.empty((idx.size, 2))
    for i, k in enumerate(idx):
        q, qd = lr.q[k], lr.qd[k]
        Jc = robot.jacobian(q)[c]
        tau = (robot.mass_matrix(q) @ lr.qdd[k] + robot.velocity_product(q, qd)
               + b * np.linalg.solve(Jc, xdd[k, c]))
        f[i] = np.linalg.solve(Jc.T, tau)
    out = np.zeros_like(x)
    for j in range(2):
        out[:, c[j]] = f[:, j] if at is None else np.interp(t, t[idx], f[:, j])
    return out


def contact_spans(segments, merge_gap: float) -> list[list]:
    """Group contact segments whose gaps are shorter than ``merge_gap`` (s)."""
    spans: list[list] = []
    for seg in sorted(segments, key=lambda s: s.start_time):
        if spans and seg.start_time - spans[-1][-1].end_time <= merge_gap:
            spans[-1].append(seg)
        else:
            spans.append([seg])
    return spans


def smooth_demonstration(log: DemonstrationLog, position_hz: float = D.POSITION_FILTER_HZ,
                         force_hz: float = D.FORCE_FILTER_HZ) -> tuple[np.ndarray, np.ndarray]:
    """Zero-phase smoothed positions (2nd order) and forces (1st order), docs/theory.md §5.4.

    Parameters
    ----------
    log : DemonstrationLog
    position_hz, force_hz : float
        Cut-off frequencies, Hz (thesis: 20 and 5).

    Returns
    -------
    position : array, shape (n, 3), m
    force : array, shape (n, 3), N
    """
    fs = 1.0 / log.sample_time
    pos = butter_lowpass(log.position, position_hz, fs, order=2, zero_phase=True)
    frc = butter_lowpass(log.force, force_hz, fs, order=1, zero_phase=True)
    return pos, frc


def _span_segment(span: list, frc: np.ndarray, min_contact: float, f_high: float):
    """The segment whose normal designs a constrained span, or ``None`` for a touch.

    A span shorter than ``min_contact`` (s), with no identified normal, or whose
    median demonstrated normal force stays below ``f_high`` (N: the replay could
    not even enter contact control) is replayed as free motion; otherwise its
    longest segment with a normal designs it.
    """
    if span[-1].end_time - span[0].start_time < min_contact:
        return None
    best = max((s for s in span if s.normal is not None),
               key=lambda s: s.end_time - s.start_time, default=None)
    if best is None:
        return None
    sl = slice(span[0].start_index, span[-1].end_index + 1)
    if np.median(-(frc[sl] @ np.asarray(best.normal, dtype=float))) < f_high:
        return None
    return best


def _offset_weight(t: np.ndarray, fn: np.ndarray, f_high: float, ramp: float,
                   ramp_out: float) -> np.ndarray:
    """Weight of the (F.4) offset over one constrained span, shape (m,), in [0, 1].

    The offset acts while the demonstrated normal force ``fn`` (N) is above
    ``f_high``: after its last crossing the setpoint returns to the demonstrated
    path, so that the free gains, back below f_low, find no offset inside the
    surface; it is faded in over ``ramp`` and out over ``ramp_out`` seconds
    (:func:`_ramp`) up to that crossing.
    """
    strong = np.flatnonzero(fn >= f_high)
    w = np.zeros(fn.size)
    if strong.size:
        last = strong[-1]
        w[:last + 1] = _ramp(t[:last + 1], ramp, ramp_out)
    return w


def plan_factor(design: DesignSpec, sample_time: float) -> int:
    """Downsampling factor from the log's rate to the plan's (``defaults.PLAN_RATE_HZ``).

    ``design.downsample`` when it is set, else ``round(1 / (PLAN_RATE_HZ * sample_time))``
    (10 for a 1 kHz log; ``sample_time`` in s).
    """
    if design.downsample is not None:
        return int(design.downsample)
    return max(1, int(round(1.0 / (D.PLAN_RATE_HZ * sample_time))))


def _lead_arm(robot: str, controlled_axes: tuple[int, ...]) -> Any:
    """The built-in 2-joint arm whose dynamics give the inertial lead (:func:`inertial_force`)."""
    from impedance_pbd.robots import get_robot

    if robot not in ("simulation", "laboratory") or len(controlled_axes) != 2:
        raise InputError(f"[design] inertial_lead: supported on the built-in 2-joint arms "
                         f"with two controlled axes, got robot {robot!r}, axes "
                         f"{list(controlled_axes)}")
    return get_robot(robot)  # M and C depend on the link parameters, fixed by the name


def _inertial_lead(arm: Any, t: np.ndarray, pos: np.ndarray, sl: slice, best: Any,
                   design: DesignSpec, c: list[int], factor: int,
                   inertia_scaling: np.ndarray) -> np.ndarray | None:
    """``K_x^-1 F_in`` over one constrained span on the controlled axes, shape (m, 2), m.

    ``None`` where the span lies out of the arm's reach (no lead: the plan's reach
    check, run by ``plan_from_log`` and ``replay``, then names the setpoints).
    ``F_in`` is :func:`inertial_force` along the demonstrated path projected onto
    the identified plane (in contact the surface blocks the normal motion; the
    demonstration's own touch-down bounces are not replayed), evaluated at the
    samples the plan keeps (every ``factor``-th) and the span's ends.
    """
    p = pos[sl]
    if not np.all(np.sqrt(np.sum(p[:, c] ** 2, axis=1)) < arm.workspace_radius):
        return None
    nrm = np.asarray(best.normal, dtype=float)
    p_s = np.asarray(best.surface_point, dtype=float)
    on_plane = p - np.outer((p - p_s) @ nrm, nrm)
    kept = np.arange(sl.start, sl.stop)
    kept = np.union1d(kept[kept % factor == 0], [sl.start, sl.stop - 1]) - sl.start
    f_in = inertial_force(arm, t[sl], on_plane, tuple(c), inertia_scaling,
                          design.inertial_lead_hz, kept)
    Kc = directional_matrix(nrm, design.k_f, design.k_p)[np.ix_(c, c)]
    return np.linalg.solve(Kc, f_in[:, c].T).T


def _span_setpoint(log: DemonstrationLog, pos: np.ndarray, frc: np.ndarray, sl: slice,
                   best: Any, w: np.ndarray, design: DesignSpec,
                   friction_compensation: bool) -> np.ndarray:
    """The constrained setpoint of one span before the inertial lead, shape (m, 3), m.

    The (F.4) offset ``n n^T F_demo / k_f`` faded by ``w`` (:func:`_offset_weight`)
    and, with ``friction_compensation``, the faded friction lead
    (:func:`impedance_pbd.perception.friction_setpoint_offset`, docs/theory.md §7).
    """
    nrm = np.asarray(best.normal, dtype=float)
    sp = replay_setpoint(pos[sl], frc[sl], nrm, design.k_f, weight=w)  # (F.4)
    if friction_compensation:
        from impedance_pbd.perception._friction import friction_setpoint_offset

        sp += w[:, None] * friction_setpoint_offset(
            best, pos[sl], frc[sl], nrm, log.sample_time, design.k_p, log.source)
    return sp


def design_plan(log: DemonstrationLog, identification: Identification, free_gains: GainSet,
                replay: ReplaySpec, design: DesignSpec | None = None, *,
                controlled_axes: tuple[int, ...] = D.CONTROLLED_AXES, robot: str = "laboratory",
                factor: int | None = None, friction_compensation: bool = False) -> ReplayPlan:
    """Build the replay plan (appendix F.3; docs/theory.md §4.5-4.6, §5.4).

    Parameters
    ----------
    log : DemonstrationLog
        The demonstration (1 kHz).
    identification : Identification
        Its identification (:func:`impedance_pbd.perception.identify`).
    free_gains : GainSet
        Free-motion gains (over the controlled axes).
    replay : ReplaySpec
        The ``[replay]`` table: the constrained damping along and across the normal
        (``damping_normal``, ``damping_tangent``, N s/m), the constrained B_theta
        (``inertia_scaling``, kg m^2) and the force hysteresis (``transition``, N).
    design : DesignSpec, optional
        The ``[design]`` table, each setting documented there (stiffness (F.3),
        smoothing, span merging, the (F.4) offset's fade, the guarded approach and
        the inertial lead); default ``DesignSpec()``, the values of
        :mod:`impedance_pbd.defaults`.
    controlled_axes : tuple of int
        Axes the controller acts on.
    robot : str
        Arm name recorded in the plan (and, for the inertial lead, the built-in arm).
    factor : int, optional
        Downsampling factor (default :func:`plan_factor`).
    friction_compensation : bool
        Beyond the thesis, off by default: lead the setpoint along the surface by
        the identified drag over ``k_p`` (faded like the (F.4) offset; needs
        ``identify(..., friction=True)``; docs/theory.md §7).

    Returns
    -------
    ReplayPlan

    Raises
    ------
    InputError
        If the identification found no constrained phase.
    """
    ds = DesignSpec() if design is None else design
    factor = plan_factor(ds, log.sample_time) if factor is None else factor
    b_c = np.asarray(replay.inertia_scaling, dtype=float)
    f_high, f_low = replay.transition.force_high, replay.transition.force_low
    contacts = identification.contact_segments
    if not contacts:
        raise InputError(f"{log.source}: no constrained phase found (no segment in contact); "
                         f"check --force-threshold or the log's force sign")
    pos, frc = smooth_demonstration(log, ds.position_filter_hz, ds.force_filter_hz)
    t = log.t
    n = t.size
    setpoint = pos.copy()
    phase = np.zeros(n, dtype=int)
    K = np.repeat(free_gains.stiffness[None], n, axis=0)
    Dm = np.repeat(free_gains.damping[None], n, axis=0)
    records: list[dict[str, Any]] = []
    velocity = derivative(pos, log.sample_time)
    arm = _lead_arm(robot, controlled_axes) if ds.inertial_lead else None
    c = list(controlled_axes)
    previous_end = -np.inf
    for span in contact_spans(contacts, ds.merge_gap):
        best = _span_segment(span, frc, ds.min_contact, f_high)
        if best is None:
            continue  # a touch, not a constrained phase: keep free-motion gains
        nrm = np.asarray(best.normal, dtype=float)
        sl = slice(span[0].start_index, span[-1].end_index + 1)
        w = _offset_weight(t[sl], -(frc[sl] @ nrm), f_high, ds.setpoint_ramp,
                           ds.setpoint_ramp_out)
        setpoint[sl] = _span_setpoint(log, pos, frc, sl, best, w, ds, friction_compensation)
        lead = None if arm is None else _inertial_lead(arm, t, pos, sl, best, ds, c, factor, b_c)
        if lead is not None:
            setpoint[sl, c] += w[:, None] * lead
        if ds.approach_speed > 0.0:
            g0 = max(previous_end, span[0].start_time - _LOOKBACK)
            gs = slice(int(np.searchsorted(t, g0, side="right")), sl.stop)
            setpoint[gs], velocity[gs] = guarded_approach(
                t[gs], setpoint[gs], velocity[gs], nrm, best.surface_point, ds.approach_speed,
                ds.approach_band, ds.approach_depth, ds.approach_catch_up)
        previous_end = span[-1].end_time
        phase[sl] = 1
        K[sl] = directional_matrix(nrm, ds.k_f, ds.k_p)  # (F.3)
        Dm[sl] = directional_matrix(nrm, replay.damping_normal, replay.damping_tangent)
        records.append({"start": float(span[0].start_time), "end": float(span[-1].end_time),
                        "normal": nrm, "surface_point": np.asarray(best.surface_point, float),
                        "segments": [int(s.index) for s in span]})
    if not records:
        raise InputError(f"{log.source}: no constrained phase of at least {ds.min_contact} s "
                         f"with an identified contact normal")
    first = records[0]["normal"]
    constrained = GainSet(directional_matrix(first, ds.k_f, ds.k_p),
                          directional_matrix(first, replay.damping_normal,
                                             replay.damping_tangent), b_c)
    # the velocity reference is the demonstrated motion's only (docs/theory.md §4.5)
    return ReplayPlan(
        t=downsample(t, factor), setpoint=downsample(setpoint, factor),
        setpoint_velocity=downsample(velocity, factor), phase=downsample(phase, factor),
        stiffness=downsample(K, factor), damping=downsample(Dm, factor),
        free_gains=free_gains, constrained_gains=constrained, f_high=f_high, f_low=f_low,
        robot=robot, controlled_axes=tuple(controlled_axes), contacts=records)
