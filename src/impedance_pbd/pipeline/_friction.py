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

from dataclasses import asdict
from typing import Any

import numpy as np

from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import Identification, identify
from impedance_pbd.pipeline._build import axis_indices, task_environment, task_plant, task_robot
from impedance_pbd.pipeline._design import design_plan, smooth_demonstration
from impedance_pbd.pipeline._evaluate import evaluate_replay
from impedance_pbd.pipeline._plan import ReplayPlan
from impedance_pbd.pipeline._replay import replay
from impedance_pbd.pipeline._run import (
    _window,
    estimator_params,
    free_gain_set,
    plan_downsample,
    prefilter,
)
from impedance_pbd.pipeline._task import TaskScenario

__all__ = ["identify_with_friction", "plan_with_friction", "friction_compensation_effect"]


def identify_with_friction(task: TaskScenario, log: DemonstrationLog) -> Identification:
    """:func:`impedance_pbd.pipeline.identify_log` with the friction fit added."""
    return identify(prefilter(log, task.identification.prefilter_hz),
                    estimator_params(task, log.sample_time), k_f=task.design.k_f,
                    k_p=task.design.k_p, friction=True)


def plan_with_friction(task: TaskScenario, log: DemonstrationLog, ident: Identification,
                       compensate: bool) -> ReplayPlan:
    """The task's plan (:func:`impedance_pbd.pipeline.plan_from_log`'s design), optionally
    with the friction lead of the setpoint."""
    ds = task.design
    return design_plan(
        log, ident, free_gain_set(task), task.replay.damping_normal,
        task.replay.damping_tangent, np.asarray(task.replay.inertia_scaling, dtype=float),
        k_f=ds.k_f, k_p=ds.k_p, controlled_axes=axis_indices(task.task.axes),
        robot=task.task.robot, f_high=task.replay.transition.force_high,
        f_low=task.replay.transition.force_low, position_hz=ds.position_filter_hz,
        force_hz=ds.force_filter_hz, factor=plan_downsample(task, log.sample_time),
        merge_gap=ds.merge_gap, min_contact=ds.min_contact, ramp=ds.setpoint_ramp,
        ramp_out=ds.setpoint_ramp_out, friction_compensation=compensate, **ds.approach())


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
