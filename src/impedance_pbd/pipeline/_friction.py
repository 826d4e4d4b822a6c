"""Replay with and without friction compensation of the setpoint (issue 14, part 1).

:func:`friction_compensation_effect` identifies a demonstration with the
friction fit (``identify(..., friction=True)``, the task's settings), designs
the task's plan twice -- the thesis's (F.4) setpoints, and the same with the
lead ``f_fric / k_p`` along the surface
(:func:`impedance_pbd.perception.friction_setpoint_offset`) -- replays both on
the task's nominal surface and reports the tangential position error and the
normal force error of each.
"""

from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any

import numpy as np

from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import Identification, identify
from impedance_pbd.pipeline._build import axis_indices, task_environment, task_plant, task_robot
from impedance_pbd.pipeline._design import design_plan, guard_plan, smooth_demonstration
from impedance_pbd.pipeline._evaluate import evaluate_replay
from impedance_pbd.pipeline._plan import ReplayPlan
from impedance_pbd.pipeline._replay import replay
from impedance_pbd.pipeline._run import (
    _window,
    estimator_params,
    free_gain_set,
    prefilter,
)
from impedance_pbd.pipeline._task import TaskScenario

__all__ = ["identify_with_friction", "plan_with_friction", "friction_compensation_effect",
           "cross_plane_lead", "friction_plan_from_log", "friction_compensated_replay",
           "compensation_report",
           "run_task_with_friction_compensation"]


def identify_with_friction(task: TaskScenario, log: DemonstrationLog) -> Identification:
    """:func:`impedance_pbd.pipeline.identify_log` with the friction fit added."""
    return identify(prefilter(log, task.identification.prefilter_hz),
                    estimator_params(task, log.sample_time), k_f=task.design.k_f,
                    k_p=task.design.k_p, friction=True)


def plan_with_friction(task: TaskScenario, log: DemonstrationLog, ident: Identification,
                       compensate: bool) -> ReplayPlan:
    """The task's plan (:func:`impedance_pbd.pipeline.plan_from_log`'s design), optionally
    with the friction compensation of the setpoint.

    With ``compensate`` the constrained setpoints lead along the surface by the
    identified drag over the tangential stiffness, ``f_fric / k_p``
    (:func:`impedance_pbd.perception.friction_setpoint_offset`, faded like the
    (F.4) offset), and the drag across the controlled plane is compensated
    through the arm (:func:`cross_plane_lead`).
    """
    ds = task.design

    def design(comp: bool) -> ReplayPlan:
        return design_plan(log, ident, free_gain_set(task), task.replay, ds,
                           controlled_axes=axis_indices(task.task.axes), robot=task.task.robot,
                           friction_compensation=comp)

    plain = design(False)
    if not compensate:
        return plain
    led = design(True)
    # the design's lead is the faded drag over k_p, in the whole tangent plane (the
    # guarded approach acts on the normal depth only, the same in both designs)
    drag = (led.setpoint - plain.setpoint) * ds.k_p
    # the cross-plane lead moves the setpoints along the normal too: guarded again, or it
    # would step into the surface past the guard (2 touch-down losses on wipe-laboratory)
    return guard_plan(cross_plane_lead(task, log, led, drag), ds)


def cross_plane_lead(task: TaskScenario, log: DemonstrationLog, plan: ReplayPlan,
                     drag: np.ndarray) -> ReplayPlan:
    """Compensate the drag across the controlled plane through the arm's kinematics.

    A 2-DOF arm's tip slides along its workspace sphere, so the drag has a
    component ``f_u`` along the uncontrolled axis; the joints balance it with
    ``J_u^T f_u``, which the Cartesian law (4.24) must supply along the
    controlled axes as ``J_c^-T J_u^T f_u`` (the force map ``A(q)``,
    :func:`impedance_pbd.pipeline._primitives.force_map`).  Uncompensated it
    loads the normal force and the tangential tracking by a posture-dependent
    amount (docs/theory.md §7); here each constrained setpoint moves by
    ``K_c^-1 J_c^-T J_u^T f_u`` along the controlled axes (``K_c`` the plan's
    stiffness (F.3)), so the controller's static force is ``A(q)`` of the
    demonstrated normal force plus the identified drag.

    Parameters
    ----------
    task : TaskScenario
    log : DemonstrationLog
        The demonstration (its smoothed motion gives the posture).
    plan : ReplayPlan
        With the in-plane friction lead.
    drag : array, shape (n, 3)
        The faded friction drag at the plan's samples, N.

    Returns
    -------
    ReplayPlan
    """
    from impedance_pbd.pipeline._primitives import _path_configurations, force_map, plan_motion

    axes = tuple(plan.controlled_axes)
    c = list(axes)
    on = np.flatnonzero(np.asarray(plan.phase) == 1)
    if on.size == 0 or len(c) == 3:
        return plan
    robot = task_robot(task)
    q = _path_configurations(robot, plan_motion(task, log, plan), axes)[on]
    f_u = np.array(drag, dtype=float)[on]
    f_u[:, c] = 0.0  # the uncontrolled component only: the in-plane part is led already
    dF = np.einsum("kij,kj->ki", force_map(robot, q, axes), f_u)
    Kc = np.asarray(plan.stiffness, dtype=float)[on][:, c][:, :, c]
    setpoint = np.array(plan.setpoint, dtype=float)
    setpoint[np.ix_(on, np.asarray(c))] += np.linalg.solve(Kc, dF[:, :, None])[:, :, 0]
    return replace(plan, setpoint=setpoint)


def friction_compensation_effect(task: TaskScenario, log: DemonstrationLog) -> dict[str, Any]:
    """Replay the task's plan with and without friction compensation on its nominal surface.

    Parameters
    ----------
    task : TaskScenario
        Its environment must have friction for the comparison to mean anything.
    log : DemonstrationLog
        The demonstration.

    Returns
    -------
    dict
        ``mu`` (identified), ``uncompensated`` and ``compensated``, each with
        ``position_error`` (tangential, m: ``max``, ``rms``, ``steady``),
        ``force_error`` (normal, N) and ``contact_losses``; ``sims`` (the two
        SimResult, not JSON) and ``t`` / ``tangential_error`` (the per-sample
        tangential error along the surface, m, shape (n, 3), per replay).
    """
    ident = identify_with_friction(task, log)
    robot, plant = task_robot(task), task_plant(task)
    env = task_environment(task)
    pos_demo, frc_demo = smooth_demonstration(log, task.design.position_filter_hz,
                                              task.design.force_filter_hz)
    tr = task.replay.transition
    out: dict[str, Any] = {"sims": {}, "tangential_error": {}}
    main = max(ident.contact_segments, key=lambda s: s.n_samples)
    assert main.quality is not None  # identify fills it for every contact segment
    out["mu"] = main.quality["friction"]["mu"]
    for key, comp in (("uncompensated", False), ("compensated", True)):
        plan = plan_with_friction(task, log, ident, comp)
        contact, _ = _window(plan, task.replay.settle)
        sim = replay(plan, robot, env, plant, time_step=task.task.time_step,
                     timing=task.replay.timing, omega_n=tr.omega_n, zeta=tr.zeta,
                     tail=task.replay.tail, metadata={"task": task.name, "surface": key})
        m = min(sim.t.size, log.t.size)
        ev = evaluate_replay(sim.t[:m], pos_demo[:m], frc_demo[:m], sim.x[:m], sim.force[:m],
                             env.plane.normal, contact, plan.controlled_axes,
                             settle=task.replay.settle, f_high=tr.force_high,
                             f_low=tr.force_low)
        out[key] = {"position_error": asdict(ev.position_error),
                    "force_error": asdict(ev.force_error),
                    "contact_losses": ev.contact_losses}
        n = np.asarray(env.plane.normal, dtype=float)
        sel = np.zeros(3)
        sel[list(plan.controlled_axes)] = 1.0
        dx = (sim.x[:m] - pos_demo[:m]) * sel
        out["tangential_error"][key] = dx - np.outer(dx @ n, n)
        out["sims"][key] = sim
        out["t"] = sim.t[:m]
        out["contact"] = contact
    return out


def friction_plan_from_log(task: TaskScenario, log: DemonstrationLog, check_reach: bool = True
                           ) -> tuple[Identification, ReplayPlan]:
    """:func:`impedance_pbd.pipeline.plan_from_log` with the friction fit and the friction lead.

    Parameters
    ----------
    task : TaskScenario
    log : DemonstrationLog
    check_reach : bool
        Refuse a plan whose setpoints the task's arm cannot reach.

    Returns
    -------
    (Identification, ReplayPlan)
        The identification carries ``quality["friction"]`` per sliding contact
        segment; the plan's constrained setpoints lead by ``f_fric / k_p``.

    Raises
    ------
    InputError
        If a constrained span has no identified friction (its contact does not
        slide), naming the log.
    """
    from impedance_pbd.pipeline._replay import check_plan_reach

    ident = identify_with_friction(task, log)
    plan = plan_with_friction(task, log, ident, True)
    if check_reach:
        check_plan_reach(plan, task_robot(task), log.source)
    return ident, plan


def _evaluation(ev: Any) -> dict[str, Any]:
    """Tangential position error, normal force error and contact losses of an evaluation."""
    return {"position_error": asdict(ev.position_error), "force_error": asdict(ev.force_error),
            "contact_losses": ev.contact_losses}


def compensation_report(ident: Identification, plan: ReplayPlan, compensated: Any,
                        uncompensated: Any) -> dict[str, Any]:
    """The ``friction_compensation`` entry of ``summary.json``.

    Parameters
    ----------
    ident : Identification
        With the friction fit.
    plan : ReplayPlan
        The compensated plan.
    compensated, uncompensated : ReplayEvaluation
        Of the compensated plan and of the thesis's plan on the same surface.

    Returns
    -------
    dict
        ``mu`` (per constrained span: the friction of the segment its design
        used), ``compensated`` and ``uncompensated`` (``position_error``,
        tangential, m; ``force_error``, normal, N; ``contact_losses``).
    """
    mus = []
    for rec in plan.contacts:
        segs = [s for s in ident.contact_segments
                if s.index in rec["segments"] and s.normal is not None]
        best = max(segs, key=lambda s: s.end_time - s.start_time)  # the design's segment
        assert best.quality is not None  # identified with friction=True (checked upstream)
        mus.append(float(best.quality["friction"]["mu"]))
    return {"mu": mus, "compensated": _evaluation(compensated),
            "uncompensated": _evaluation(uncompensated)}


def friction_compensated_replay(task: TaskScenario, log: DemonstrationLog,
                                progress: Any = None) -> dict[str, Any]:
    """Replay the friction-compensated plan on the task's surfaces; the plain one to compare.

    Parameters
    ----------
    task : TaskScenario
    log : DemonstrationLog
    progress : callable, optional
        Receives one line per replay.

    Returns
    -------
    dict
        ``identification`` and ``plan`` (:func:`friction_plan_from_log`),
        ``replays`` and ``warnings`` (:func:`impedance_pbd.pipeline.replay_task`
        of the compensated plan) and ``friction_compensation``
        (:func:`compensation_report` on the nominal surface, against the
        thesis's (F.4) setpoints with the same identification and gains).
    """
    from impedance_pbd.pipeline._run import replay_task

    say = progress or (lambda _m: None)
    ident, plan = friction_plan_from_log(task, log)
    replays, warnings = replay_task(task, plan, log, say)
    say("replay without friction compensation on the nominal surface (for comparison)")
    plain = plan_with_friction(task, log, ident, False)
    unc = replay_task(replace(task, perturbation=()), plain, log)[0][0].evaluation
    return {"identification": ident, "plan": plan, "replays": replays, "warnings": warnings,
            "friction_compensation": compensation_report(ident, plan, replays[0].evaluation,
                                                         unc)}


def run_task_with_friction_compensation(task: TaskScenario, progress: Any = None
                                        ) -> tuple[Any, dict[str, Any]]:
    """:func:`impedance_pbd.pipeline.run_task` with the friction-compensated plan.

    Returns
    -------
    (TaskResult, dict)
        The result (identification with friction, compensated plan and its
        replays) and the ``friction_compensation`` report of
        :func:`friction_compensated_replay`.
    """
    import time

    from impedance_pbd.pipeline._demonstrate import demonstrate
    from impedance_pbd.pipeline._run import TaskResult

    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    say(f"demonstration: the virtual hand guides the {task.task.robot} arm")
    demo = demonstrate(task)
    t1 = time.perf_counter()
    say("identification with friction, design with the friction lead, replays")
    g = friction_compensated_replay(task, demo.log, say)
    timings = {"demonstration": t1 - t0, "identification_design_replay":
               time.perf_counter() - t1}
    result = TaskResult(task=task, demonstration=demo, log=demo.log,
                        identification=g["identification"], plan=g["plan"],
                        replays=g["replays"],
                        warnings=list(g["identification"].warnings) + list(g["warnings"]),
                        timings=timings)
    return result, g["friction_compensation"]
