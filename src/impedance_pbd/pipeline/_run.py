"""The whole programming-by-demonstration pipeline on one task scenario.

``run_task`` chains the plain functions of this package -- demonstrate,
identify, design, replay, evaluate -- and returns one :class:`TaskResult`;
it reads and writes no files (the CLI does that).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.contact import Environment, KelvinVoigt
from impedance_pbd.control import apparent_stiffness
from impedance_pbd.errors import InputError
from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import EstimatorParams, Identification, identify
from impedance_pbd.pipeline._build import (
    axis_indices,
    perturbed,
    task_environment,
    task_plant,
    task_robot,
)
from impedance_pbd.pipeline._demonstrate import Demonstration, demonstrate
from impedance_pbd.pipeline._design import design_plan, plan_factor, smooth_demonstration
from impedance_pbd.pipeline._evaluate import ReplayEvaluation, evaluate_replay
from impedance_pbd.pipeline._plan import GainSet, ReplayPlan
from impedance_pbd.pipeline._replay import check_torque_limits, replay
from impedance_pbd.pipeline._task import PerturbationSpec, TaskScenario
from impedance_pbd.signals import butter_lowpass
from impedance_pbd.simulation import SimResult

__all__ = ["ReplayOutcome", "TaskResult", "run_task", "estimator_params", "prefilter",
           "free_gain_set", "with_force_sign", "identify_log", "plan_downsample",
           "plan_from_log", "replay_task",
           "predicted_force"]

Progress = Callable[[str], None]


@dataclass(frozen=True)
class ReplayOutcome:
    """One replay and its evaluation.

    Attributes
    ----------
    perturbation : PerturbationSpec
    environment : Environment
    sim : SimResult
    evaluation : ReplayEvaluation
    predicted_force : float or None
        Steady normal force predicted by (6.7) for this environment, N.
    """

    perturbation: PerturbationSpec
    environment: Environment
    sim: SimResult
    evaluation: ReplayEvaluation
    predicted_force: float | None


@dataclass(frozen=True)
class TaskResult:
    """Everything the pipeline produced for one task."""

    task: TaskScenario
    demonstration: Demonstration | None
    log: DemonstrationLog
    identification: Identification
    plan: ReplayPlan
    replays: list[ReplayOutcome]
    warnings: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)

    def _repr_html_(self) -> str:
        from impedance_pbd._html import fmt, html_summary

        main = max(self.identification.contact_segments, default=None,
                   key=lambda s: s.end_time - s.start_time)
        facts = [("task", self.task.name), ("robot", self.task.task.robot),
                 ("contact (identified)", "-" if main is None else
                  f"{main.start_time:.3f}-{main.end_time:.3f} s, k_app "
                  f"{fmt(main.apparent_stiffness, 'N/m')}"),
                 ("plan", f"{self.plan.t.size} samples, {len(self.plan.contacts)} constrained "
                          "phase(s)"),
                 ("warnings", str(len(self.warnings)))]
        rows = []
        for r in self.replays:
            ev = r.evaluation.to_dict()
            rows.append((r.perturbation.name, fmt(ev.get("mean_force_replay"), "N"),
                         fmt(ev["force_error"]["steady"], "N"),
                         fmt(1e3 * ev["position_error"]["max"], "mm"),
                         fmt(ev["impact"]["peak"], "N"), str(ev["contact_losses"])))
        return html_summary("Task result", facts, ("surface", "mean force", "steady force error",
                                                    "max tangential error", "impact peak",
                                                    "contact losses"), rows)


def estimator_params(task: TaskScenario, sample_time: float | None = None,
                     axes: tuple[int, ...] | None = None) -> EstimatorParams:
    """The identification settings of a task.

    Parameters
    ----------
    task : TaskScenario
    sample_time : float, optional
        The log's sample interval, s (default: the task's simulation step).
        The estimator always runs at the rate of the log it is given.
    axes : tuple of int, optional
        Identified components (default: the task's axes).
    """
    ts = task.task.time_step if sample_time is None else float(sample_time)
    return task.identification.params(axis_indices(task.task.axes) if axes is None else axes,
                                      ts)


def prefilter(log: DemonstrationLog, cutoff: float) -> DemonstrationLog:
    """Zero-phase 4th-order Butterworth low-pass of positions and forces.

    Run forward and backward (filtfilt), so that it neither delays the
    force nor leaves a decaying tail after a release: contact boundaries
    found on the filtered force are where the force as measured changed
    (a causal filter's tail placed releases up to 3 s late on noise-free
    logs).  Because the same linear filter acts on position and force, the
    linear contact model (3.5) between them is unchanged.  ``cutoff <= 0``,
    or a cut-off at or above 0.4 times the sampling rate (nothing to
    remove), returns ``log`` unchanged.

    Parameters
    ----------
    log : DemonstrationLog
    cutoff : float
        Hz.

    Returns
    -------
    DemonstrationLog
    """
    fs = 1.0 / log.sample_time
    if cutoff <= 0 or cutoff >= 0.4 * fs:
        return log
    return DemonstrationLog(
        t=log.t, position=butter_lowpass(log.position, cutoff, fs, order=4, zero_phase=True),
        force=butter_lowpass(log.force, cutoff, fs, order=4, zero_phase=True),
        extra=dict(log.extra), source=log.source, notes=log.notes)


def with_force_sign(log: DemonstrationLog, sign: int) -> DemonstrationLog:
    """The log with its force columns multiplied by ``sign`` (+1 or -1).

    ``-1`` turns the reaction on the robot (what an F/T sensor reads) into
    the force applied to the environment, the convention of every log
    (README, "Demonstration log").

    Parameters
    ----------
    log : DemonstrationLog
    sign : {1, -1}

    Returns
    -------
    DemonstrationLog
    """
    if sign not in (1, -1):
        raise InputError(f"--force-sign: expected 1 or -1, got {sign!r}")
    if sign == 1:
        return log
    return DemonstrationLog(t=log.t, position=log.position, force=-np.asarray(log.force),
                            extra=dict(log.extra), source=log.source, notes=log.notes)


def free_gain_set(task: TaskScenario) -> GainSet:
    """Free-motion gains of the task's replay (over the controlled axes)."""
    from impedance_pbd.scenarios._build import cartesian_gain

    fr = task.replay.free
    robot = task_robot(task)
    b = robot.rotor_inertia if fr.inertia_scaling is None else fr.inertia_scaling
    return GainSet(cartesian_gain(fr.stiffness, task.task.axes, "replay.free.stiffness"),
                   cartesian_gain(fr.damping, task.task.axes, "replay.free.damping"),
                   np.asarray(b, dtype=float))


def identify_log(task: TaskScenario, log: DemonstrationLog,
                 axes: tuple[int, ...] | None = None) -> Identification:
    """Identify ``log`` with a task's settings: the one identification of every command.

    ``plan``, ``replay``, ``demo`` and ``identify --scenario`` all call this,
    so the same log gives the same segments, normals and stiffness whichever
    command runs it: the task's prefilter (:func:`prefilter`), its estimator
    settings at the log's own sample rate and its design stiffness.

    Parameters
    ----------
    task : TaskScenario
    log : DemonstrationLog
    axes : tuple of int, optional
        Identified components (default: the task's axes).

    Returns
    -------
    Identification
    """
    return identify(prefilter(log, task.identification.prefilter_hz),
                    estimator_params(task, log.sample_time, axes),
                    k_f=task.design.k_f, k_p=task.design.k_p)


def plan_downsample(task: TaskScenario, sample_time: float) -> int:
    """Downsampling factor from the log's rate to the plan's (``PLAN_RATE_HZ``).

    The task's ``[design] downsample`` when it sets one, else
    ``round(1 / (PLAN_RATE_HZ * sample_time))`` (10 for a 1 kHz log).
    """
    return plan_factor(task.design, sample_time)


def plan_from_log(task: TaskScenario, log: DemonstrationLog, check_reach: bool = True
                  ) -> tuple[Identification, ReplayPlan]:
    """Identify ``log`` and design its replay plan with the task's settings.

    Parameters
    ----------
    task : TaskScenario
    log : DemonstrationLog
    check_reach : bool
        Refuse a plan whose setpoints the task's arm cannot reach (as
        ``replay`` does); off for a plan meant for another arm than the task's.

    Returns
    -------
    (Identification, ReplayPlan)
    """
    ident = identify_log(task, log)
    plan = design_plan(log, ident, free_gain_set(task), task.replay, task.design,
                       controlled_axes=axis_indices(task.task.axes), robot=task.task.robot)
    from impedance_pbd.pipeline._replay import check_plan_reach

    if check_reach:
        check_plan_reach(plan, task_robot(task), log.source)  # plan and replay alike
    return ident, plan


def predicted_force(plan: ReplayPlan, environment: Environment, k_f: float,
                    window: tuple[float, float]) -> float | None:
    """Steady normal force that (6.7) predicts on ``environment``.

    The setpoint lies ``F_demo / k_f`` inside the demonstrated surface (F.4);
    on a plane with stiffness ``k_E`` at signed distance ``offset`` the force
    is ``k_E k_f / (k_E + k_f) (F_demo / k_f + offset)``.  ``None`` for a
    tilted plane or a nonlinear law.

    Parameters
    ----------
    plan : ReplayPlan
    environment : Environment
        The surface replayed on.
    k_f : float
        Stiffness along the normal, N/m.
    window : (float, float)
        Steady window, s.

    Parameters
    ----------
    task : TaskScenario
    plan : ReplayPlan
    log : DemonstrationLog
        The demonstration the replays are compared with.
    progress : callable, optional
        Receives one line per replay.
    """
    law = environment.law
    if not isinstance(law, KelvinVoigt):
        return None
    n_env = environment.plane.normal / np.linalg.norm(environment.plane.normal)
    n_plan = np.asarray(plan.contacts[0]["normal"], dtype=float)
    if abs(float(n_env @ n_plan)) < math.cos(math.radians(1.0)):
        return None
    sel = (plan.t >= window[0]) & (plan.t <= window[1]) & (plan.phase == 1)
    if not sel.any():
        return None
    # depth of the setpoint below the replayed surface, along its normal
    depth = (environment.plane.point - plan.setpoint[sel]) @ n_env
    return float(np.mean(np.maximum(depth, 0.0)) * apparent_stiffness(law.stiffness, k_f))


def _window(plan: ReplayPlan, settle: float) -> tuple[tuple[float, float], tuple[float, float]]:
    spans = [(c["start"], c["end"]) for c in plan.contacts]
    t0, t1 = max(spans, key=lambda s: s[1] - s[0])
    return (t0, t1), (t0 + settle, t1 - settle)


def replay_task(task: TaskScenario, plan: ReplayPlan, log: DemonstrationLog,
                progress: Progress | None = None) -> tuple[list[ReplayOutcome], list[str]]:
    """Replay ``plan`` on the task's nominal and perturbed environments and evaluate.

    Parameters
    ----------
    task : TaskScenario
    plan : ReplayPlan
    log : DemonstrationLog
        The demonstration the replays are compared with.
    progress : callable, optional
        Receives one line per replay.

    Returns
    -------
    (list of ReplayOutcome, list of str)
        The replays and the warnings (contact losses, torque limits).
    """
    say = progress or (lambda _m: None)
    robot = task_robot(task)
    plant = task_plant(task)
    pos_demo, frc_demo = smooth_demonstration(log, task.design.position_filter_hz,
                                              task.design.force_filter_hz)
    contact, steady = _window(plan, task.replay.settle)
    tr = task.replay.transition
    out: list[ReplayOutcome] = []
    warnings: list[str] = []
    for p in perturbed(task):
        env = task_environment(task, p)
        say(f"replay on the {p.name} surface")
        sim = replay(plan, robot, env, plant, time_step=task.task.time_step,
                     timing=task.replay.timing, omega_n=tr.omega_n, zeta=tr.zeta,
                     tail=task.replay.tail, metadata={"task": task.name, "surface": p.name})
        m = min(sim.t.size, log.t.size)
        ev = evaluate_replay(sim.t[:m], pos_demo[:m], frc_demo[:m], sim.x[:m], sim.force[:m],
                             env.plane.normal, contact, plan.controlled_axes,
                             settle=task.replay.settle, f_high=tr.force_high,
                             f_low=tr.force_low)
        if ev.contact_losses:
            warnings.append(f"{p.name} surface: the replay lost contact {ev.contact_losses} "
                            f"time(s) during the constrained phase")
        out.append(ReplayOutcome(p, env, sim, ev,
                                 predicted_force(plan, env, task.design.k_f, steady)))
    if np.any(np.isfinite(plant.torque_limit)):
        from impedance_pbd.simulation import track_cartesian

        names = tuple(AXIS_NAMES[i] for i in plan.controlled_axes)
        zeros = np.zeros_like(plan.setpoint)
        lr = track_cartesian(robot, plan.setpoint, zeros, zeros, names, out[0].sim.q[0])
        idx = np.clip(np.searchsorted(log.t, plan.t), 0, log.t.size - 1)
        warnings += check_torque_limits(robot, plant, plan, lr.q, pos_demo[idx])
    return out, warnings


def run_task(task: TaskScenario, progress: Progress | None = None,
             on_identified: Callable[[Identification, ReplayPlan], None] | None = None
             ) -> TaskResult:
    """Demonstrate, identify, design, replay and evaluate a task scenario.

    Parameters
    ----------
    task : TaskScenario
    progress : callable, optional
        Called with one short line per stage.
    on_identified : callable, optional
        Called with the identification and the plan before the replays (the
        demo starts drawing the identification figures there).

    Returns
    -------
    TaskResult
    """
    say = progress or (lambda _m: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    say(f"demonstration: the virtual hand guides the {task.task.robot} arm")
    demo = demonstrate(task)
    timings["demonstration"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    say("identification: recursive estimate, discontinuities, batch estimates, normal")
    ident, plan = plan_from_log(task, demo.log)
    timings["identification_and_design"] = time.perf_counter() - t1
    if on_identified is not None:
        on_identified(ident, plan)
    t2 = time.perf_counter()
    replays, warnings = replay_task(task, plan, demo.log, say)
    warnings = list(ident.warnings) + list(warnings)
    timings["replay"] = time.perf_counter() - t2
    return TaskResult(task=task, demonstration=demo, log=demo.log, identification=ident,
                      plan=plan, replays=replays, warnings=warnings, timings=timings)


def summarize(result: TaskResult) -> dict[str, Any]:
    """The figures of ``summary.json`` (see the README for the schema).

    Parameters
    ----------
    result : TaskResult

    Returns
    -------
    dict
        JSON-able (via :func:`impedance_pbd._io.to_jsonable`); SI units.
    """
    task = result.task
    env = task_environment(task)
    n_true = env.plane.normal / np.linalg.norm(env.plane.normal)
    idn = []
    for seg in result.identification.contact_segments:
        d: dict[str, Any] = {"start": seg.start_time, "end": seg.end_time,
                             "apparent_stiffness": seg.apparent_stiffness,
                             "apparent_stiffness_uncertainty": seg.apparent_stiffness_uncertainty,
                             "environment_stiffness": seg.environment_stiffness,
                             "environment_stiffness_uncertainty":
                                 seg.environment_stiffness_uncertainty}
        if seg.normal is not None:
            ang = math.degrees(math.acos(min(1.0, abs(float(seg.normal @ n_true)))))
            d["normal"] = seg.normal
            d["normal_error_deg"] = ang
            d["surface_point"] = seg.surface_point
            d["surface_distance_error"] = float(abs((seg.surface_point - env.plane.point)
                                                    @ n_true))
        idn.append(d)
    kv = task.identification.kv
    out: dict[str, Any] = {
        "task": task.name,
        "robot": task.task.robot,
        "controlled_axes": list(task.task.axes),
        "true_surface": {"point": env.plane.point, "normal": n_true,
                         "stiffness": getattr(env.law, "stiffness", None),
                         "apparent_stiffness_expected":
                             apparent_stiffness(env.law.stiffness, kv)
                             if env.law is not None else None},
        "identification": {
            "discontinuities": [{"onset_time": d.onset_time, "detection_time": d.detection_time,
                                 "kind": d.kind} for d in result.identification.discontinuities],
            "contact_segments": idn},
        "plan": {"samples": int(result.plan.t.size), "sample_time": result.plan.sample_time,
                 "contacts": result.plan.contacts},
        "replays": {},
        "warnings": result.warnings,
        "timings_s": result.timings,
        "units": {"force": "N", "position": "m", "time": "s", "stiffness": "N/m"},
        "thesis": {"C8_impact_peak_N": 31.0, "C8_impact_duration_s": 0.02,
                   "C5_max_x_error_m": 0.0031, "C5_max_force_error_N": 3.89,
                   "C6_steady_x_error_m": 0.00176, "C6_steady_force_error_N": 1.76},
    }
    if result.demonstration is not None:
        out["demonstration"] = {"contact_gained": result.demonstration.contact[0],
                                "contact_lost": result.demonstration.contact[1],
                                "duration": float(result.log.duration)}
    for r in result.replays:
        ev = r.evaluation.to_dict()
        ev["predicted_force"] = r.predicted_force
        if r.predicted_force is not None:
            ev["prediction_error"] = ev["mean_force_replay"] - r.predicted_force
        ev["perturbation"] = {"offset": r.perturbation.offset,
                              "stiffness_scale": r.perturbation.stiffness_scale,
                              "tilt_deg": r.perturbation.tilt}
        out["replays"][r.perturbation.name] = ev
    return out
