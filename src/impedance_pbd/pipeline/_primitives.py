"""Movement primitives for plans that generalise (beyond the thesis: its 7.2, issue 14).

A replay plan is encoded as two discrete dynamic movement primitives (DMP) in
the formulation of Hoffmann et al. (ICRA 2009), which, unlike the original
one, does not scale the learned shape by ``g - x0`` (so a component that does
not move in the demonstration stays well defined) and is invariant to a
translation of start and goal::

    tau v' = K (g - x) - D v - K (g - x0) s + K f(s),    tau x' = v,
    tau s' = -alpha s,    f(s) = s sum_i psi_i(s) w_i / sum_i psi_i(s)

with Gaussian bases ``psi_i`` spread evenly in time over the primitive's
duration ``tau``.  The *approach* primitive covers the free motion from the
plan's start to the first constrained phase, the *task* primitive the rest
(constrained motion, release, free retreat).  The stiffness, damping and
phase schedules are carried along the phase variable (they are stored per
sample of each primitive with its ``s``).

:meth:`PlanPrimitives.generalise` gives the plan from another start point
and on a surface moved by a known offset: the approach runs from the new
start to the shifted first contact setpoint, the task primitive is shifted as
a whole (which, by the invariance, translates it exactly).
:func:`generalised_replay` then re-solves the constrained setpoints for the
moved posture (:func:`repose_setpoints`): a 2-DOF arm balances the drag across
its controlled plane through ``A(q) = J_c^-T J^T`` (:func:`force_map`), which
changes with the posture (docs/theory.md §7).

Units: m, s, N/m, N s/m.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from impedance_pbd.defaults import IK_TOLERANCE
from impedance_pbd.errors import InputError
from impedance_pbd.pipeline._plan import ReplayPlan

#: Gaussian bases per second of a primitive
BASES_PER_SECOND = 30.0
#: natural frequency of the transformation system, Hz
BANDWIDTH_HZ = 4.0

#: Decay rate of the canonical system's phase, 1/(primitive duration) (exp(-4) at the end).
_ALPHA = 4.0

__all__ = ["DMP", "PlanPrimitives", "encode_plan", "plan_motion", "plan_force",
           "force_map", "repose_setpoints", "write_primitives", "read_primitives"]


@dataclass(frozen=True)
class DMP:
    """One discrete movement primitive in 3-D (see the module docstring).

    Attributes
    ----------
    duration : float
        ``tau``, s.
    start, goal : ndarray, shape (3,)
        ``x0``, ``g`` of the demonstration, m.
    weights : ndarray, shape (n_basis, 3)
        Of the forcing term, m (dimensionless ``f`` times length).
    centers, widths : ndarray, shape (n_basis,)
        Of the Gaussian bases in ``s``.
    alpha : float
        Canonical-system decay (``s(tau) = exp(-alpha)``).
    K, D : float
        Transformation-system stiffness and damping (critically damped, 1/s^2 and 1/s
        in units of ``tau``).
    """

    duration: float
    start: np.ndarray
    goal: np.ndarray
    weights: np.ndarray
    centers: np.ndarray
    widths: np.ndarray
    alpha: float = _ALPHA
    K: float = 400.0
    D: float = 40.0

    def phase(self, t: np.ndarray) -> np.ndarray:
        """Phase variable ``s`` at times ``t`` from the primitive's start (s)."""
        return np.exp(-self.alpha * np.asarray(t, dtype=float) / self.duration)

    def _basis(self, s: np.ndarray) -> np.ndarray:
        psi = np.exp(-self.widths * (s[:, None] - self.centers) ** 2)
        return psi * s[:, None] / np.maximum(psi.sum(axis=1, keepdims=True), 1e-300)

    def forcing(self, s: np.ndarray) -> np.ndarray:
        """``f(s)``, shape (n, 3), m."""
        return self._basis(np.asarray(s, dtype=float)) @ self.weights

    @classmethod
    def fit(cls, t: np.ndarray, x: np.ndarray, n_basis: int | None = None, alpha: float = _ALPHA,
            K: float | None = None, ridge: float = 1e-10) -> DMP:
        """Learn a primitive from a sampled path.

        Parameters
        ----------
        t : array, shape (n,)
            Times, s (uniform).
        x : array, shape (n, 3)
            Path, m.
        n_basis : int, optional
            Default ``BASES_PER_SECOND`` per second of the path (at least 20).
        alpha : float
        K : float, optional
            Default ``(2 pi BANDWIDTH_HZ tau)^2``: the transformation system's
            natural frequency ``sqrt(K) / tau`` is ``BANDWIDTH_HZ`` whatever the
            duration.
        ridge : float
            Relative Tikhonov regularisation of the weights.

        Returns
        -------
        DMP
        """
        t = np.asarray(t, dtype=float) - float(t[0])
        x = np.asarray(x, dtype=float)
        tau = float(t[-1]) if t[-1] > 0 else 1.0
        n_basis = max(20, int(round(BASES_PER_SECOND * tau))) if n_basis is None else n_basis
        K = (2.0 * math.pi * BANDWIDTH_HZ * tau) ** 2 if K is None else float(K)
        D = 2.0 * math.sqrt(K)
        dt = float(t[1] - t[0]) if t.size > 1 else 1.0
        xd = np.gradient(x, dt, axis=0)
        xdd = np.gradient(xd, dt, axis=0)
        centers = np.exp(-alpha * np.linspace(0.0, 1.0, n_basis))
        gaps = np.abs(np.diff(centers))
        widths = 1.0 / np.concatenate([gaps, gaps[-1:]]) ** 2
        proto = cls(tau, x[0], x[-1], np.zeros((n_basis, 3)), centers, widths, alpha, K, D)
        s = proto.phase(t)
        g, x0 = x[-1], x[0]
        target = (tau**2 * xdd + D * tau * xd) / K - (g - x) + np.outer(s, g - x0)
        Phi = proto._basis(s)
        A = Phi.T @ Phi
        A += ridge * np.trace(A) / n_basis * np.eye(n_basis)
        w = np.linalg.solve(A, Phi.T @ target)
        return replace(proto, weights=w)

    def rollout(self, t: np.ndarray, start: np.ndarray | None = None,
                goal: np.ndarray | None = None, substeps: int = 10
                ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate the primitive at times ``t`` (from its start), optionally re-targeted.

        Parameters
        ----------
        t : array, shape (n,)
            s, from 0, uniform.
        start, goal : array, shape (3,), optional
            New ``x0``, ``g`` (default the demonstration's), m.
        substeps : int
            Euler substeps per sample.

        Returns
        -------
        x, xd : ndarray, shape (n, 3)
            m, m/s.
        """
        t = np.asarray(t, dtype=float)
        x0 = self.start if start is None else np.asarray(start, dtype=float)
        g = self.goal if goal is None else np.asarray(goal, dtype=float)
        tau, K, D = self.duration, self.K, self.D
        x = x0.copy()
        v = np.zeros(3)
        out_x = np.empty((t.size, 3))
        out_v = np.empty((t.size, 3))
        dt = float(t[1] - t[0]) / substeps if t.size > 1 else 0.0
        tk = 0.0
        for k in range(t.size):
            while tk < t[k] - 1e-12:
                s = math.exp(-self.alpha * tk / tau)
                f = self.forcing(np.array([s]))[0]
                a = (K * (g - x) - D * v - K * (g - x0) * s + K * f) / tau
                v = v + dt * a
                x = x + dt * v / tau
                tk += dt
            out_x[k] = x
            out_v[k] = v / tau
        return out_x, out_v

    def to_dict(self) -> dict[str, Any]:
        return {"duration": self.duration, "start": self.start, "goal": self.goal,
                "weights": self.weights, "centers": self.centers, "widths": self.widths,
                "alpha": self.alpha, "K": self.K, "D": self.D}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DMP:
        arr = {k: np.asarray(d[k], dtype=float)
               for k in ("start", "goal", "weights", "centers", "widths")}
        return cls(float(d["duration"]), arr["start"], arr["goal"], arr["weights"],
                   arr["centers"], arr["widths"], float(d["alpha"]), float(d["K"]),
                   float(d["D"]))


@dataclass(frozen=True)
class PlanPrimitives:
    """A plan as an approach and a task primitive plus its schedules.

    Attributes
    ----------
    plan : ReplayPlan
        The encoded plan (its gains, hysteresis, robot and schedules are reused).
    split : int
        Index of the first constrained sample (start of the task primitive).
    approach, task : DMP
        Of the demonstrated motion (the setpoints less ``offset``).
    offset : ndarray, shape (n, 3)
        The setpoints' (F.4) force offset ``n n^T F / k_f`` (faded), m: a force
        setpoint, not a motion, so carried along the phase variable like the
        stiffness rather than encoded (its fast fade-out at a release would
        otherwise need many more bases).
    """

    plan: ReplayPlan
    split: int
    approach: DMP
    task: DMP
    offset: np.ndarray

    def reproduction_error(self) -> float:
        """Largest distance of the nominal rollout from the plan's setpoints, m."""
        return float(np.max(np.linalg.norm(self.generalise().setpoint - self.plan.setpoint,
                                           axis=1)))

    def generalise(self, start: np.ndarray | None = None,
                   shift: np.ndarray | None = None) -> ReplayPlan:
        """The plan from ``start`` on a surface moved by ``shift``.

        Parameters
        ----------
        start : array, shape (3,), optional
            New start point, m (default the plan's, shifted).
        shift : array, shape (3,), optional
            Offset of the surface (and so of every contact setpoint), m.

        Returns
        -------
        ReplayPlan
            Same times, schedules (stiffness, damping, phase) and gains; the
            setpoints and their velocity from the primitives; contacts moved.
        """
        p = self.plan
        d = np.zeros(3) if shift is None else np.asarray(shift, dtype=float)
        x0 = self.approach.start + d if start is None else np.asarray(start, dtype=float)
        t = p.t - p.t[0]
        i = self.split
        xa, va = self.approach.rollout(t[: i + 1], start=x0, goal=self.approach.goal + d)
        xt, vt = self.task.rollout(t[i:] - t[i], start=self.task.start + d,
                                   goal=self.task.goal + d)
        setpoint = np.vstack([xa[:i], xt]) + self.offset
        velocity = np.vstack([va[:i], vt])
        contacts = [{**c, "surface_point": np.asarray(c["surface_point"], float) + d}
                    for c in p.contacts]
        return replace(p, setpoint=setpoint, setpoint_velocity=velocity, contacts=contacts)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the two primitives, the split time and the schedules along ``s``."""
        p = self.plan
        t = p.t - p.t[0]
        i = self.split
        return {
            "format": "impedance-pbd primitives", "version": 1,
            "model": "discrete DMP (Hoffmann et al. 2009)",
            "sample_time": float(p.t[1] - p.t[0]), "t0": float(p.t[0]),
            "split_time": float(t[i]),
            "approach": self.approach.to_dict(), "task": self.task.to_dict(),
            "schedule": {
                "approach_s": self.approach.phase(t[:i]), "task_s": self.task.phase(t[i:] - t[i]),
                "phase": p.phase, "stiffness": p.stiffness, "damping": p.damping,
                "setpoint_offset": self.offset},
        }


def encode_plan(plan: ReplayPlan, motion: np.ndarray | None = None,
                n_basis: int | None = None) -> PlanPrimitives:
    """Encode a plan as an approach and a task primitive.

    Parameters
    ----------
    plan : ReplayPlan
        Must have a constrained phase.
    motion : array, shape (n, 3), optional
        The demonstrated motion at the plan's samples (the setpoints without
        the (F.4) offset; :func:`plan_motion`), m; default the setpoints.
    n_basis : int, optional
        Gaussian bases per primitive (default by duration, :meth:`DMP.fit`).

    Returns
    -------
    PlanPrimitives
    """
    on = np.flatnonzero(np.asarray(plan.phase) == 1)
    if on.size == 0:
        raise InputError("primitives: the plan has no constrained phase")
    i = int(on[0])
    if i < 2:
        raise InputError("primitives: the plan starts in contact; there is no approach")
    t = plan.t - plan.t[0]
    x = plan.setpoint if motion is None else np.asarray(motion, dtype=float)
    if x.shape != plan.setpoint.shape:
        raise InputError(f"primitives: motion has shape {x.shape}, expected "
                         f"{plan.setpoint.shape}")
    approach = DMP.fit(t[: i + 1], x[: i + 1], n_basis)
    task = DMP.fit(t[i:] - t[i], x[i:], n_basis)
    return PlanPrimitives(plan, i, approach, task, plan.setpoint - x)


def _at_plan_samples(task: Any, log: Any, plan: ReplayPlan, which: int) -> np.ndarray:
    """The design's smoothed demonstration (``which``: 0 path, 1 force) at the plan's
    samples (:func:`impedance_pbd.pipeline._design.smooth_demonstration`, downsampled by
    :func:`impedance_pbd.pipeline._design.plan_factor`)."""
    from impedance_pbd.pipeline._design import plan_factor, smooth_demonstration
    from impedance_pbd.signals import downsample

    smoothed = smooth_demonstration(log, task.design.position_filter_hz,
                                    task.design.force_filter_hz)[which]
    x = downsample(smoothed, plan_factor(task.design, log.sample_time))
    if x.shape != plan.setpoint.shape:
        raise InputError("primitives: the log does not match the plan's samples")
    return x


def plan_motion(task: Any, log: Any, plan: ReplayPlan) -> np.ndarray:
    """The demonstrated motion at the plan's samples: the design's smoothed path, downsampled.

    Parameters
    ----------
    task : TaskScenario
        Whose ``[design]`` filter settings and downsampling made ``plan``.
    log : DemonstrationLog
    plan : ReplayPlan

    Returns
    -------
    ndarray, shape (n, 3)
        m.
    """
    return _at_plan_samples(task, log, plan, 0)


def plan_force(task: Any, log: Any, plan: ReplayPlan) -> np.ndarray:
    """The demonstrated force at the plan's samples: the design's smoothed force, downsampled.

    Parameters
    ----------
    task : TaskScenario
    log : DemonstrationLog
    plan : ReplayPlan

    Returns
    -------
    ndarray, shape (n, 3)
        Force applied to the environment, N.
    """
    return _at_plan_samples(task, log, plan, 1)


def _path_configurations(robot: Any, x: np.ndarray, axes: tuple[int, ...]) -> np.ndarray:
    """Link configurations (n, 2) putting the tip on ``x`` (n, 3) along ``axes``, rad."""
    from impedance_pbd._geometry import AXIS_NAMES
    from impedance_pbd.pipeline._build import on_workspace
    from impedance_pbd.simulation import track_cartesian

    q0 = robot.inverse_kinematics(on_workspace(robot, x[0], axes, "plan setpoint"),
                                  branch=1, tol=IK_TOLERANCE)
    zeros = np.zeros_like(x)
    return track_cartesian(robot, x, zeros, zeros, tuple(AXIS_NAMES[i] for i in axes), q0).q


def force_map(robot: Any, q: np.ndarray, axes: tuple[int, ...]) -> np.ndarray:
    """``A(q) = J_c(q)^-T J(q)^T``: the force along the controlled axes equivalent to a 3-D one.

    A 2-DOF arm balances a force ``f`` (3,) at its tip with the joint torques
    ``J(q)^T f`` (the rest state (4.35)-(4.36)); its Cartesian controller
    (4.24) acts only along the controlled axes ``c``, ``tau = J_c^T F_c``, so
    it must supply ``F_c = A(q) f``.  ``A`` is the identity on the
    controlled components and maps the uncontrolled one (the friction drag
    across the controlled plane while the tip slides along the workspace
    sphere) into them, by a posture-dependent amount (docs/theory.md §7).

    Parameters
    ----------
    robot : Robot
    q : array, shape (n, 2)
        Link configurations, rad.
    axes : tuple of int
        The two controlled axes.

    Returns
    -------
    ndarray, shape (n, 2, 3)
        Dimensionless.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.empty((q.shape[0], 2, 3))
    c = list(axes)
    for k in range(q.shape[0]):
        J = robot.jacobian(q[k])
        out[k] = np.linalg.solve(J[c].T, J.T)
    return out


def _sliding_direction(robot: Any, q: np.ndarray, normal: np.ndarray,
                       axes: tuple[int, ...]) -> np.ndarray:
    """Unit direction (n, 3) in which the tip slides for a motion along the surface's
    tangent within the controlled plane: ``P_t J J_c^-1 t_c`` (the uncontrolled
    coordinate follows from the kinematics), ``P_t = I - n n^T``."""
    c = list(axes)
    n = np.asarray(normal, dtype=float)
    t_c = np.zeros(3)
    t_c[c] = [-n[c[1]], n[c[0]]]  # in the controlled plane, perpendicular to n
    t_c /= np.linalg.norm(t_c)
    out = np.empty((q.shape[0], 3))
    for k in range(q.shape[0]):
        J = robot.jacobian(q[k])
        v = J @ np.linalg.solve(J[c], t_c[c])
        v -= (v @ n) * n
        out[k] = v / np.linalg.norm(v)
    return out


def _rotate_about(normal: np.ndarray, a: np.ndarray, b: np.ndarray,
                  v: np.ndarray) -> np.ndarray:
    """Rotate the rows of ``v`` (n, 3) about ``normal`` by the angles taking ``a`` to ``b``
    (unit rows in the plane perpendicular to ``normal``), Rodrigues' formula."""
    n = np.asarray(normal, dtype=float)
    cos = np.sum(a * b, axis=1)[:, None]
    sin = (np.cross(a, b) @ n)[:, None]
    return v * cos + np.cross(n, v) * sin + np.outer(v @ n, n) * (1.0 - cos)


def repose_setpoints(plan: ReplayPlan, moved: ReplayPlan, robot: Any, force: np.ndarray,
                     motion: np.ndarray, moved_motion: np.ndarray) -> ReplayPlan:
    """Re-solve the (F.4) setpoints of a generalised plan for its new posture.

    The nominal plan's constrained setpoints make the controller supply
    ``F_c = A(q) f`` (:func:`force_map`) for the demonstrated force ``f`` at
    the nominal posture ``q``.  At the moved plan's posture ``q'`` the tip
    slides in another direction across the controlled plane (the
    uncontrolled coordinate follows the kinematics), so the same normal
    force and drag give ``f'``: ``f``'s tangential part turned about the
    normal from the nominal sliding direction to the moved one.  So that the
    moved replay presses and drags as the nominal one does, each constrained
    setpoint is moved along the controlled axes by
    ``K_c^-1 (A(q') f' - A(q) f)`` (``K_c`` the plan's stiffness (F.3)
    there): the static balance (4.35)-(4.36) of the nominal replay carried
    to the new posture (docs/theory.md §7).  Free samples are left as they are.

    Parameters
    ----------
    plan : ReplayPlan
        The nominal plan.
    moved : ReplayPlan
        Its generalisation (:meth:`PlanPrimitives.generalise`), same samples.
    robot : Robot
        The plan's arm.
    force : array, shape (n, 3)
        Demonstrated force at the plan's samples (:func:`plan_force`), N.
    motion, moved_motion : array, shape (n, 3)
        The demonstrated motion (:func:`plan_motion`) and the moved one (the
        moved setpoints less the (F.4) offset), m: where the tip is.

    Returns
    -------
    ReplayPlan
        ``moved`` with the constrained setpoints re-solved.
    """
    axes = tuple(moved.controlled_axes)
    c = list(axes)
    q0 = _path_configurations(robot, np.asarray(motion, float), axes)
    q1 = _path_configurations(robot, np.asarray(moved_motion, float), axes)
    setpoint = np.array(moved.setpoint, dtype=float)
    phase = np.asarray(moved.phase)
    for rec in moved.contacts:
        on = np.flatnonzero((phase == 1) & (moved.t >= rec["start"] - 1e-9)
                            & (moved.t <= rec["end"] + 1e-9))
        if on.size == 0:
            continue
        n = np.asarray(rec["normal"], dtype=float)
        f = np.asarray(force, dtype=float)[on]
        f1 = _rotate_about(n, _sliding_direction(robot, q0[on], n, axes),
                           _sliding_direction(robot, q1[on], n, axes), f)
        dF = (np.einsum("kij,kj->ki", force_map(robot, q1[on], axes), f1)
              - np.einsum("kij,kj->ki", force_map(robot, q0[on], axes), f))
        Kc = np.asarray(moved.stiffness, dtype=float)[on][:, c][:, :, c]
        setpoint[np.ix_(on, np.asarray(c))] += np.linalg.solve(Kc, dF[:, :, None])[:, :, 0]
    return replace(moved, setpoint=setpoint)


def write_primitives(prims: PlanPrimitives, path: str | Path) -> None:
    """Write ``primitives.json`` (:meth:`PlanPrimitives.to_dict`)."""
    from impedance_pbd._io import write_json

    write_json(Path(path), prims.to_dict())


def read_primitives(path: str | Path, plan: ReplayPlan) -> PlanPrimitives:
    """Read ``primitives.json`` for ``plan`` (the plan it was written with)."""
    d = json.loads(Path(path).read_text())
    if d.get("format") != "impedance-pbd primitives":
        raise InputError(f"{path}: not an impedance-pbd primitives file")
    t = plan.t - plan.t[0]
    i = int(np.argmin(np.abs(t - float(d["split_time"]))))
    offset = np.asarray(d["schedule"]["setpoint_offset"], dtype=float)
    return PlanPrimitives(plan, i, DMP.from_dict(d["approach"]), DMP.from_dict(d["task"]),
                          offset)


def shifted_task_and_log(task: Any, log: Any, shift: np.ndarray) -> tuple[Any, Any]:
    """The task with its surface moved by ``shift`` and the demonstration moved with it.

    ``log`` must be a DemonstrationLog (a dataclass); ``task`` a TaskScenario.

    What a generalised replay is compared with: the demonstrated motion and
    force as they would be on the moved surface (perturbations move along).
    """
    d = np.asarray(shift, dtype=float)
    env = task.environment
    task2 = replace(task, environment=replace(
        env, point=tuple(float(v) for v in np.asarray(env.point, dtype=float) + d)))
    log2 = replace(log, position=np.asarray(log.position, dtype=float) + d,
                   source=f"{log.source} (moved by {d.tolist()} m)")
    return task2, log2


def generalised_replay(task: Any, log: Any, start: np.ndarray | None = None,
                       shift: np.ndarray | None = None, progress: Any = None,
                       repose: bool = True, friction_compensation: bool = False
                       ) -> dict[str, Any]:
    """Replay a task's plan from ``start`` on its surface moved by ``shift`` (no new demonstration).

    Parameters
    ----------
    task : TaskScenario
    log : DemonstrationLog
        The one demonstration.
    start : array, shape (3,), optional
        Start point of the replay, m (default the plan's, moved by ``shift``).
    shift : array, shape (3,), optional
        Offset of the surface, m.
    progress : callable, optional
    repose : bool
        Re-solve the constrained setpoints for the moved posture
        (:func:`repose_setpoints`; default).  ``False`` replays the primitives'
        translated setpoints as they are (the arm's posture then changes how
        the friction across the controlled plane loads the normal force).
    friction_compensation : bool
        Generalise the friction-compensated plan
        (:func:`impedance_pbd.pipeline._friction.friction_plan_from_log`)
        instead of the thesis's.

    Returns
    -------
    dict
        ``identification``, ``plan`` (the nominal one), ``primitives``,
        ``generalised_plan``, ``task`` and ``log`` (moved; before the first
        contact the adapted approach instead of the demonstrated one), ``replays`` and
        ``warnings`` (:func:`impedance_pbd.pipeline.replay_task` of the
        generalised plan on the moved task).
    """
    from impedance_pbd.pipeline._build import task_robot
    from impedance_pbd.pipeline._design import guard_plan
    from impedance_pbd.pipeline._replay import check_plan_reach
    from impedance_pbd.pipeline._run import plan_from_log, replay_task

    d = np.zeros(3) if shift is None else np.asarray(shift, dtype=float)
    if friction_compensation:
        from impedance_pbd.pipeline._friction import friction_plan_from_log

        ident, plan = friction_plan_from_log(task, log)
    else:
        ident, plan = plan_from_log(task, log)
    motion = plan_motion(task, log, plan)
    prims = encode_plan(plan, motion)
    robot = task_robot(task)
    plan2 = prims.generalise(start, d)
    check_plan_reach(plan2, robot, f"{log.source} (generalised)")
    # the adapted motion: where the tip goes (the moved setpoints less the (F.4) offset)
    moved_motion = plan2.setpoint - prims.offset
    if repose:
        plan2 = repose_setpoints(plan, plan2, robot, plan_force(task, log, plan), motion,
                                 moved_motion)
    # the adapted approach lands where the moved surface is: guarded as the design is
    # (docs/theory.md §4.6), or a start further away lands faster and rebounds
    plan2 = guard_plan(plan2, task.design)
    task2, log2 = shifted_task_and_log(task, log, d)
    # before the first contact the reference is the adapted approach (the primitive's
    # motion), not the demonstrated one: what the replay is compared with and what the
    # torque check assumes the arm follows
    t_split = float(plan.t[prims.split])
    early = log2.t < t_split
    pos2 = np.array(log2.position, dtype=float)
    for j in range(3):
        pos2[early, j] = np.interp(log2.t[early], plan2.t, moved_motion[:, j])
    log2 = replace(log2, position=pos2)
    replays, warnings = replay_task(task2, plan2, log2, progress)
    return {"identification": ident, "plan": plan, "primitives": prims,
            "generalised_plan": plan2, "task": task2, "log": log2, "replays": replays,
            "warnings": warnings}
