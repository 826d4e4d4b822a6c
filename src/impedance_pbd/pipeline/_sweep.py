"""Robustness sweeps: replay one taught plan over many perturbed surfaces, gains and seeds.

A sweep replays a plan (from a ``plan.json`` or designed from a demonstration
log) on a grid -- or a Latin-hypercube sample -- of surface perturbations
(offset along the normal, stiffness, tilt, friction), optionally for several
gain settings (``k_f``, ``k_p``, constrained damping, hysteresis thresholds)
and several simulated demonstrations (hand-path seeds), evaluates every replay
like ``summary.json`` does, and finds the region where the task *holds* by
criteria the user sets (:class:`Criteria`).

Execution (:func:`run_sweep`): in process (``workers=1``), on a local pool of
worker processes (the default, one per core: each loads the compiled kernels
once), or on a Dask cluster (``client=`` a :class:`distributed.Client`, or
``scheduler=`` an address or ``"local"`` for a :class:`distributed.LocalCluster`).
Work is split into chunks of points that share a plan; every point is
computed from its own inputs only, so the result is the same bit for bit
whatever the number of workers or the order they finish in.  A point that
raises is recorded with its error (its figures NaN) and the sweep goes on.
Finished chunks are appended to a checkpoint file as they arrive, so an
interrupted sweep resumes (``resume=True``) without recomputing them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd.errors import InputError

__all__ = ["SweepAxis", "Criteria", "SweepSpec", "SweepResult", "parse_axes", "lhs_points",
           "grid_points", "run_sweep", "summarize_sweep", "sweep_columns", "read_source",
           "PERTURBATION_VARIABLES", "GAIN_VARIABLES", "METRIC_COLUMNS"]

#: Swept surface variables and their units.
PERTURBATION_VARIABLES = {"offset": "m", "stiffness": "N/m", "stiffness_scale": "",
                          "tilt": "deg", "friction": ""}
#: Swept gains and their units (``damping`` sets the constrained damping along the normal).
GAIN_VARIABLES = {"k_f": "N/m", "k_p": "N/m", "damping_normal": "N s/m",
                  "damping_tangent": "N s/m", "f_high": "N", "f_low": "N"}
_GAIN_ALIASES = {"damping": "damping_normal", "kf": "k_f", "kp": "k_p"}
#: Gains that change the plan's design and so need the demonstration log.
_DESIGN_GAINS = ("k_f", "k_p", "damping_normal", "damping_tangent")

#: Evaluation figures of every replay (``summary.json``'s, flattened), in column order.
METRIC_COLUMNS = (
    "position_error_max", "position_error_rms", "position_error_steady",
    "force_error_max", "force_error_rms", "force_error_steady", "force_error_relative",
    "impact_time", "impact_peak", "impact_duration", "impact_steady",
    "contact_losses", "contact_gained", "mean_force_demo", "mean_force_replay",
    "predicted_force", "prediction_error")


# --------------------------------------------------------------------------- specification
@dataclass(frozen=True)
class SweepAxis:
    """One swept variable.

    Attributes
    ----------
    name : str
        A key of :data:`PERTURBATION_VARIABLES` or :data:`GAIN_VARIABLES`.
    values : tuple of float
        The grid values, in the variable's unit.
    log : bool
        Logarithmic spacing (also the Latin-hypercube scale).
    """

    name: str
    values: tuple[float, ...]
    log: bool = False

    @property
    def lo(self) -> float:
        """Smallest value, in the variable's unit."""
        return float(min(self.values))

    @property
    def hi(self) -> float:
        """Largest value, in the variable's unit."""
        return float(max(self.values))


def _number(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{where}: expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: expected a finite number, got {text!r}")
    return v


def parse_axes(text: str | Iterable[str] | None, option: str, allowed: dict[str, str]
               ) -> list[SweepAxis]:
    """Parse ``name=START:STOP:N[:log],name=V,...`` into sweep axes.

    Parameters
    ----------
    text : str or iterable of str or None
        One option value, or several (repeated options); comma-separated
        entries.  ``START:STOP:N`` gives ``N`` evenly spaced values (``:log``:
        logarithmically spaced, both ends positive); a single number gives one
        value.
    option : str
        Names the option in messages (``--grid``, ``--gains``).
    allowed : dict
        Variable names accepted (with their units).

    Returns
    -------
    list of SweepAxis
        In the order given; an error names a repeated or unknown variable.
    """
    if text is None:
        return []
    parts = [text] if isinstance(text, str) else list(text)
    out: list[SweepAxis] = []
    for entry in (e.strip() for p in parts for e in p.split(",")):
        if not entry:
            continue
        name, sep, spec = entry.partition("=")
        name = _GAIN_ALIASES.get(name.strip(), name.strip()) if allowed is GAIN_VARIABLES \
            else name.strip()
        where = f"{option} {entry}"
        if not sep or not spec.strip():
            raise InputError(f"{where}: expected NAME=START:STOP:N[:log] or NAME=VALUE")
        if name not in allowed:
            raise InputError(f"{where}: unknown variable {name!r}; expected one of "
                             f"{', '.join(allowed)}")
        if any(a.name == name for a in out):
            raise InputError(f"{where}: {name} is given twice")
        f = spec.strip().split(":")
        log = False
        if len(f) == 4:
            if f[3].strip() != "log":
                raise InputError(f"{where}: the 4th field must be 'log', got {f[3]!r}")
            log = True
            f = f[:3]
        if len(f) == 1:
            values: tuple[float, ...] = (_number(f[0], where),)
        elif len(f) == 3:
            a, b = _number(f[0], where), _number(f[1], where)
            try:
                n = int(f[2])
            except ValueError:
                raise InputError(f"{where}: N must be an integer, got {f[2]!r}") from None
            if n < 1 or n > 10000:
                raise InputError(f"{where}: N must be between 1 and 10000, got {n}")
            if log:
                if not (a > 0 and b > 0):
                    raise InputError(f"{where}: a logarithmic range needs positive ends")
                vals = np.geomspace(a, b, n)
            else:
                vals = np.linspace(a, b, n)
            values = tuple(float(v) for v in vals)
        else:
            raise InputError(f"{where}: expected NAME=START:STOP:N[:log] or NAME=VALUE")
        out.append(SweepAxis(name, values, log))
    names = [a.name for a in out]
    if "stiffness" in names and "stiffness_scale" in names:
        raise InputError(f"{option}: give stiffness (N/m) or stiffness_scale, not both")
    return out


@dataclass(frozen=True)
class Criteria:
    """When does a replay count as the task holding?  (All must be met.)

    Attributes
    ----------
    max_force_error : float
        Steady normal-force error over the demonstrated mean force (0.2 = 20 %).
    max_impact : float
        Impact peak, N.
    max_contact_losses : int
        Contact losses during the constrained phase.
    max_position_error : float
        Steady tangential position error, m.
    """

    max_force_error: float = D.MAX_FORCE_ERROR
    max_impact: float = D.MAX_IMPACT
    max_contact_losses: int = D.MAX_CONTACT_LOSSES
    max_position_error: float = D.MAX_POSITION_ERROR

    def holds(self, row: dict[str, Any]) -> bool:
        """Whether one evaluated replay (a row of the sweep table) meets every criterion."""
        if row.get("error"):
            return False
        vals = [row["force_error_relative"], row["impact_peak"], row["contact_losses"],
                row["position_error_steady"], row["contact_gained"]]
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            return False
        return bool(row["force_error_relative"] <= self.max_force_error
                    and row["impact_peak"] <= self.max_impact
                    and row["contact_losses"] <= self.max_contact_losses
                    and row["position_error_steady"] <= self.max_position_error)

    def describe(self) -> str:
        """The criteria as one sentence (units shown)."""
        return (f"steady force error <= {self.max_force_error * 100:g} % of the demonstrated "
                f"force, impact peak <= {self.max_impact:g} N, contact losses <= "
                f"{self.max_contact_losses}, steady tangential error <= "
                f"{self.max_position_error * 1e3:g} mm")


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes
    ----------
    grid : tuple of SweepAxis
        Surface variables (:data:`PERTURBATION_VARIABLES`).
    gains : tuple of SweepAxis
        Gain variables (:data:`GAIN_VARIABLES`); the task's (or plan's) own
        value is added to each axis, so the nominal setting is always swept.
    lhs : int or None
        Latin-hypercube sample of this many surfaces over the grid's ranges
        instead of the full grid.
    lhs_seed : int
        Seed of the Latin-hypercube sample.
    seeds : int
        Simulated demonstrations of the task (hand-path seeds ``seed + 1 ..
        seed + N``) swept besides the input.
    """

    grid: tuple[SweepAxis, ...] = ()
    gains: tuple[SweepAxis, ...] = ()
    lhs: int | None = None
    lhs_seed: int = 0
    seeds: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {"grid": [dataclasses.asdict(a) for a in self.grid],
                "gains": [dataclasses.asdict(a) for a in self.gains],
                "lhs": self.lhs, "lhs_seed": self.lhs_seed, "seeds": self.seeds}


def grid_points(axes: tuple[SweepAxis, ...]) -> list[dict[str, float]]:
    """Full factorial of the axes' values (the last axis varies fastest)."""
    if not axes:
        return [{}]
    return [dict(zip([a.name for a in axes], combo, strict=True))
            for combo in itertools.product(*[a.values for a in axes])]


def lhs_points(axes: tuple[SweepAxis, ...], n: int, seed: int = 0) -> list[dict[str, float]]:
    """A Latin-hypercube sample of ``n`` points over the axes' ranges.

    Each axis is cut into ``n`` equal strata (of its logarithm for a log
    axis) and every stratum holds one point; the sample is a function of
    ``(axes, n, seed)`` only.

    Parameters
    ----------
    axes : tuple of SweepAxis
    n : int
        Number of points.
    seed : int

    Returns
    -------
    list of dict
        ``n`` points, each ``{name: value}``.
    """
    if n < 1:
        raise InputError(f"--lhs: expected a positive number of points, got {n}")
    rng = np.random.default_rng(seed)
    cols = {}
    for a in axes:
        u = (rng.permutation(n) + rng.random(n)) / n
        if a.log:
            cols[a.name] = np.exp(np.log(a.lo) + u * (np.log(a.hi) - np.log(a.lo)))
        else:
            cols[a.name] = a.lo + u * (a.hi - a.lo)
    return [{k: float(v[i]) for k, v in cols.items()} for i in range(n)]


# --------------------------------------------------------------------------- sources
def read_source(path: str | os.PathLike):
    """Read a sweep's input: a ``plan.json`` (or a directory holding one) or a log.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    (str, object)
        ``("plan", ReplayPlan)`` or ``("log", DemonstrationLog)``.
    """
    from impedance_pbd.logs import read_log
    from impedance_pbd.pipeline._plan import read_plan_json

    p = Path(path)
    if p.is_dir():
        if not (p / "plan.json").is_file():
            raise InputError(f"{p}: a directory without plan.json; give a plan.json or a log")
        p = p / "plan.json"
    if p.name.endswith(".json"):
        return "plan", read_plan_json(p)
    return "log", read_log(p)


@dataclass(frozen=True)
class _Context:
    """Everything a worker needs, sent once per worker."""

    task: Any
    kind: str  # "log" | "plan"
    source: Any  # DemonstrationLog | ReplayPlan
    seeds: tuple[int | None, ...]  # None: the input
    gain_settings: tuple[dict, ...]
    f_high: float  # nominal hysteresis: contact losses are counted with these
    f_low: float


@dataclass(frozen=True)
class _Bundle:
    """A plan with what its evaluation needs."""

    plan: Any
    position_ref: np.ndarray  # (n, 3) m, on the replay's 1 kHz grid
    force_ref: np.ndarray  # (n, 3) N
    contact: tuple[float, float]
    steady: tuple[float, float]
    k_f: float


def _rows3(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for ``a`` (n, 3), element-wise (the same bits at any memory alignment)."""
    return a[:, 0] * v[0] + a[:, 1] * v[1] + a[:, 2] * v[2]


def _predicted_force(plan, environment, k_f: float, window: tuple[float, float]
                     ) -> float | None:
    """(6.7) as :func:`impedance_pbd.pipeline.predicted_force`, summed element-wise."""
    from impedance_pbd.contact import KelvinVoigt
    from impedance_pbd.control import apparent_stiffness

    law = environment.law
    if not isinstance(law, KelvinVoigt):
        return None
    n_env = environment.plane.normal / np.linalg.norm(environment.plane.normal)
    n_plan = np.asarray(plan.contacts[0]["normal"], dtype=float)
    if abs(float(np.sum(n_env * n_plan))) < math.cos(math.radians(1.0)):
        return None
    sel = (plan.t >= window[0]) & (plan.t <= window[1]) & (plan.phase == 1)
    if not sel.any():
        return None
    depth = _rows3(environment.plane.point - plan.setpoint[sel], n_env)
    return float(np.mean(np.maximum(depth, 0.0)) * apparent_stiffness(law.stiffness, k_f))


def _reference_from_plan(plan, time_step: float, tail: float):
    """Demonstration reference encoded in a plan (no log): path and (F.4) force.

    The position is the setpoint (its (F.4) offset lies along the normal,
    which the evaluation projects out in contact); the force is the one the
    offset encodes, ``k_n (p_s - x_ref) . n`` pushed along ``-n`` during each
    constrained phase (``k_n = n^T K_x n``).
    """
    from impedance_pbd.pipeline._replay import upsample_plan

    t, x, _v, K, _D, ph = upsample_plan(plan, time_step, tail)
    f = np.zeros_like(x)
    for c in plan.contacts:
        n = np.asarray(c["normal"], float)
        n = n / np.linalg.norm(n)
        sel = (ph == 1) & (t >= c["start"] - 1e-9) & (t <= c["end"] + 1e-9)
        Kn = _rows3(K[sel].reshape(-1, 3), n).reshape(-1, 3)  # K n, row by row
        kn = _rows3(Kn, n)
        depth = np.maximum(_rows3(np.asarray(c["surface_point"], float) - x[sel], n), 0.0)
        f[sel] = -(kn * depth)[:, None] * n
    return x, f


def _task_with_gains(task, gains: dict):
    d, r = task.design, task.replay
    d = dataclasses.replace(d, k_f=gains.get("k_f", d.k_f), k_p=gains.get("k_p", d.k_p))
    tr = dataclasses.replace(r.transition, force_high=gains.get("f_high", r.transition.force_high),
                             force_low=gains.get("f_low", r.transition.force_low))
    r = dataclasses.replace(r, damping_normal=gains.get("damping_normal", r.damping_normal),
                            damping_tangent=gains.get("damping_tangent", r.damping_tangent),
                            transition=tr)
    return dataclasses.replace(task, design=d, replay=r)


def _build_plans(ctx: _Context, source_index: int) -> list:
    """The plans of one source (input or seed) for every gain setting; errors as strings."""
    from impedance_pbd.pipeline._build import axis_indices, task_robot
    from impedance_pbd.pipeline._demonstrate import demonstrate
    from impedance_pbd.pipeline._design import design_plan, smooth_demonstration
    from impedance_pbd.pipeline._replay import check_plan_reach
    from impedance_pbd.pipeline._run import _window, free_gain_set, identify_log

    task = ctx.task
    seed = ctx.seeds[source_index]
    out: list = []
    try:
        if seed is None and ctx.kind == "plan":
            base = ctx.source
            for g in ctx.gain_settings:
                plan = dataclasses.replace(base, f_high=g.get("f_high", base.f_high),
                                           f_low=g.get("f_low", base.f_low))
                if plan.f_low > plan.f_high:
                    out.append(f"InputError: f_low {plan.f_low} N exceeds f_high "
                               f"{plan.f_high} N")
                    continue
                pos, frc = _reference_from_plan(plan, task.task.time_step, task.replay.tail)
                contact, steady = _window(plan, task.replay.settle)
                n0 = np.asarray(plan.contacts[0]["normal"], float)
                kf = float(_rows3(plan.constrained_gains.stiffness, n0) @ n0)
                out.append(_Bundle(plan, pos, frc, contact, steady, kf))
            return out
        if seed is None:
            log = ctx.source
        else:
            t2 = dataclasses.replace(task, demonstration=dataclasses.replace(
                task.demonstration, seed=int(seed)))
            log = demonstrate(t2).log
        ident = identify_log(task, log)
        pos, frc = smooth_demonstration(log, task.design.position_filter_hz,
                                        task.design.force_filter_hz)
    except Exception as exc:  # recorded for every point of this source
        return [f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
                for _ in ctx.gain_settings]
    for g in ctx.gain_settings:
        try:
            tg = _task_with_gains(task, g)
            ds, rp = tg.design, tg.replay
            if rp.transition.force_low > rp.transition.force_high:
                raise InputError(f"f_low {rp.transition.force_low} N exceeds f_high "
                                 f"{rp.transition.force_high} N")
            plan = design_plan(log, ident, free_gain_set(tg), rp, ds,
                               controlled_axes=axis_indices(tg.task.axes), robot=tg.task.robot)
            check_plan_reach(plan, task_robot(tg), log.source)
            contact, steady = _window(plan, rp.settle)
            out.append(_Bundle(plan, pos, frc, contact, steady, float(ds.k_f)))
        except Exception as exc:
            out.append(f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
    return out


def _perturbation(task, point: dict):
    from impedance_pbd.pipeline._task import PerturbationSpec

    k_env = float(task.environment.stiffness)
    scale = point.get("stiffness_scale", 1.0)
    if "stiffness" in point:
        scale = point["stiffness"] / k_env
    return PerturbationSpec(name="sweep", offset=float(point.get("offset", 0.0)),
                            stiffness_scale=float(scale), tilt=float(point.get("tilt", 0.0)),
                            friction=float(point.get("friction", -1.0)))


def _nan_metrics() -> dict[str, float]:
    return {k: float("nan") for k in METRIC_COLUMNS}


def _prepare(ctx: _Context, bundle: _Bundle):
    """The replay inputs of ``bundle``'s plan, packed once for all its surfaces.

    Returns ``(setup, packed)`` of :func:`~impedance_pbd.pipeline._replay.replay_inputs`
    and :func:`~impedance_pbd.simulation.pack_inputs` on the task's nominal surface
    (only ``setup.environment`` and ``packed["env"]`` change per point), or the
    exception they raised, which every point of the chunk then reports.
    """
    from impedance_pbd.pipeline._build import task_environment, task_plant, task_robot
    from impedance_pbd.pipeline._replay import replay_inputs
    from impedance_pbd.simulation._runner import pack_inputs

    task = ctx.task
    tr = task.replay.transition
    try:
        setup, initial, refs = replay_inputs(
            bundle.plan, task_robot(task), task_environment(task), task_plant(task),
            time_step=task.task.time_step, timing=task.replay.timing, omega_n=tr.omega_n,
            zeta=tr.zeta, tail=task.replay.tail)
        return setup, pack_inputs(setup, initial, refs)
    except Exception as exc:
        return exc


def _run_point(ctx: _Context, bundle: _Bundle, point: dict, prepared=None) -> dict[str, Any]:
    """Replay and evaluate one surface; ``prepared``: :func:`_prepare`'s (made here if None).

    The same figures, bit for bit, as ``replay`` on the point's surface: the
    references and gains do not depend on the surface.
    """
    from impedance_pbd.pipeline._build import task_environment
    from impedance_pbd.pipeline._evaluate import evaluate_replay
    from impedance_pbd.simulation._runner import simulate_packed

    task = ctx.task
    p = _perturbation(task, point)
    if not p.stiffness_scale > 0:
        raise InputError(f"stiffness scale {p.stiffness_scale} is not positive")
    if not -45.0 <= p.tilt <= 45.0:
        raise InputError(f"tilt {p.tilt} deg is outside -45..45 deg")
    env = task_environment(task, p)
    plan = bundle.plan
    prepared = _prepare(ctx, bundle) if prepared is None else prepared
    if isinstance(prepared, Exception):
        raise prepared
    setup, packed = prepared
    sim = simulate_packed(dataclasses.replace(setup, environment=env),
                          {**packed, "env": env.kernel_params()})
    m = min(sim.t.size, bundle.position_ref.shape[0])
    if not (np.all(np.isfinite(sim.x[:m])) and np.all(np.isfinite(sim.force[:m]))):
        raise FloatingPointError("the simulation diverged (non-finite state)")
    ev = evaluate_replay(sim.t[:m], bundle.position_ref[:m], bundle.force_ref[:m], sim.x[:m],
                         sim.force[:m], env.plane.normal, bundle.contact, plan.controlled_axes,
                         settle=task.replay.settle, f_high=ctx.f_high, f_low=ctx.f_low)
    pf = _predicted_force(plan, env, bundle.k_f, bundle.steady)
    fd = ev.mean_force_demo
    rel = (ev.force_error.steady / abs(fd)) if math.isfinite(fd) and fd != 0 else float("nan")
    return {
        "position_error_max": ev.position_error.max, "position_error_rms": ev.position_error.rms,
        "position_error_steady": ev.position_error.steady,
        "force_error_max": ev.force_error.max, "force_error_rms": ev.force_error.rms,
        "force_error_steady": ev.force_error.steady, "force_error_relative": float(rel),
        "impact_time": ev.impact.time, "impact_peak": ev.impact.peak,
        "impact_duration": ev.impact.duration, "impact_steady": ev.impact.steady,
        "contact_losses": float(ev.contact_losses), "contact_gained": ev.contact_gained,
        "mean_force_demo": ev.mean_force_demo, "mean_force_replay": ev.mean_force_replay,
        "predicted_force": float("nan") if pf is None else float(pf),
        "prediction_error": float("nan") if pf is None else float(ev.mean_force_replay - pf),
    }


# worker-side state (set once per worker process by the pool's initializer)
_WORKER_CTX: _Context | None = None


def _warm_kernels() -> None:
    """Load the compiled kernels a replay calls (numba loads a cached kernel at its first
    call, about a second per worker): three samples of a replay-like simulation."""
    from impedance_pbd.contact import Environment
    from impedance_pbd.control import ControllerConfig, ImpedanceGains, Transition
    from impedance_pbd.robots import SimulationArm
    from impedance_pbd.simulation import (
        GainSchedule,
        InitialState,
        ReferenceInputs,
        SimulationSetup,
        motor_side_reference,
        simulate,
        track_cartesian,
    )

    robot = SimulationArm()
    q0 = np.array([0.6, -0.9])
    x = np.tile(robot.forward_kinematics(q0), (3, 1))
    z = np.zeros_like(x)
    lr = track_cartesian(robot, x, z, z, ("x", "y"), q0)
    th, thd, thdd = motor_side_reference(robot, lr.q, lr.qd, lr.qdd)
    g = ImpedanceGains(stiffness_x=np.asarray(1000.0), damping_x=np.asarray(10.0),
                       inertia_scaling=np.asarray(0.1))
    ctrl = ControllerConfig(law="cartesian", axes=("x", "y"), free=g, constrained=g,
                            transition=Transition(), timing="sampled")
    refs = ReferenceInputs(t=np.arange(3) * 1e-3, x=lr.x, xd=lr.xd, theta=th, thetad=thd,
                           thetadd=thdd, constrained_schedule=GainSchedule(
                               stiffness_x=np.tile(np.eye(3), (3, 1, 1))))
    simulate(SimulationSetup(robot, ctrl, Environment(law=None)), InitialState(q=lr.q[0]),
             refs)


def _init_worker(ctx: _Context) -> None:
    """Pool initializer: keep the context and load the compiled kernels, once per worker."""
    global _WORKER_CTX
    _WORKER_CTX = ctx
    _warm_kernels()


def _task_chunk(ctx: _Context | None, bundle, points: list[tuple[int, dict]]) -> list[dict]:
    ctx = ctx if ctx is not None else _WORKER_CTX
    assert ctx is not None  # given, or set by the worker initializer
    rows = []
    # the references and gains of the chunk's plan, built once for all its surfaces
    prepared = None if isinstance(bundle, str) else _prepare(ctx, bundle)
    for pid, point in points:
        if isinstance(bundle, str):
            rows.append({"point": pid, **_nan_metrics(), "error": f"plan: {bundle}"})
            continue
        try:
            rows.append({"point": pid, **_run_point(ctx, bundle, point, prepared),
                         "error": None})
        except Exception as exc:
            msg = str(exc).splitlines()[0] if str(exc) else ""
            rows.append({"point": pid, **_nan_metrics(), "error": f"{type(exc).__name__}: {msg}"})
    return rows


# --------------------------------------------------------------------------- executors
class _Serial:
    """In-process execution (``workers=1``)."""

    workers = 1

    def __init__(self, ctx: _Context) -> None:
        self.ctx = ctx

    def submit(self, fn, *args):
        from concurrent.futures import Future

        f: Future = Future()
        try:
            f.set_result(fn(self.ctx, *args))
        except BaseException as exc:  # pragma: no cover - the task functions catch errors
            f.set_exception(exc)
        return f

    def wait(self, pending):
        return set(pending), set()

    def share(self, objs: list) -> list:
        return objs

    def close(self) -> None:
        pass


class _Pool:
    """A local pool of worker processes (spawned: each imports the package once)."""

    def __init__(self, ctx: _Context, workers: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers
        self.ex = ProcessPoolExecutor(max_workers=workers,
                                      mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_init_worker, initargs=(ctx,))

    def submit(self, fn, *args):
        return self.ex.submit(fn, None, *args)

    def wait(self, pending):
        from concurrent.futures import FIRST_COMPLETED, wait

        done, rest = wait(pending, return_when=FIRST_COMPLETED)
        return done, rest

    def share(self, objs: list) -> list:
        return objs

    def close(self) -> None:
        self.ex.shutdown(wait=True, cancel_futures=True)


class _Dask:
    """A Dask cluster: a given client, a running scheduler's address or a LocalCluster."""

    def __init__(self, ctx: _Context, workers: int, client=None, scheduler: str | None = None
                 ) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError("--scheduler: Dask is not installed; pip install "
                             "'impedance-pbd[sweep]'") from None
        self.cluster = None
        self.own = client is None
        if client is None:
            if scheduler in (None, "local"):
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                            processes=True, dashboard_address=None)
                client = Client(self.cluster)
            else:
                try:
                    client = Client(scheduler, timeout=30)
                except (OSError, TimeoutError, ValueError) as exc:
                    raise InputError(f"--scheduler {scheduler}: cannot connect ({exc})") \
                        from None
        self.client = client
        self.workers = max(1, sum(int(v) for v in client.nthreads().values()))
        self.ctx = client.scatter(ctx, broadcast=True)

    def submit(self, fn, *args):
        return self.client.submit(fn, self.ctx, *args, pure=False)

    def wait(self, pending):
        from distributed import wait

        res = wait(list(pending), return_when="FIRST_COMPLETED")
        return set(res.done), set(res.not_done)

    def share(self, objs: list) -> list:
        """Send each plan to the cluster once; chunks then refer to it."""
        return [o if isinstance(o, str) else self.client.scatter(o) for o in objs]

    def close(self) -> None:
        if self.own:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


# --------------------------------------------------------------------------- the sweep
@dataclass
class SweepResult:
    """A finished sweep.

    Attributes
    ----------
    rows : list of dict
        One per point, in point order (:func:`sweep_columns` gives the columns).
    spec : SweepSpec
    variables : list of str
        The swept surface variables.
    gain_names : list of str
    nominal : dict
        The nominal value of every surface variable and gain.
    task : TaskScenario
    source : str
        The input file.
    computed : int
        Points computed by this call (the others came from the checkpoint).
    seconds : float
        Wall time of this call, s.
    """

    rows: list[dict[str, Any]]
    spec: SweepSpec
    variables: list[str]
    gain_names: list[str]
    nominal: dict[str, float]
    task: Any
    source: str
    computed: int = 0
    seconds: float = 0.0
    workers: int = 1
    extra: dict[str, Any] = field(default_factory=dict)


def _config_hash(task_text: str, source_bytes_hash: str, spec: SweepSpec) -> str:
    blob = json.dumps({"task": task_text, "source": source_bytes_hash, "spec": spec.to_dict(),
                       "version": 1}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _load_checkpoint(path: Path, config: str) -> dict[int, dict]:
    rows: dict[int, dict] = {}
    if not path.is_file():
        return rows
    with open(path, encoding="utf-8") as fh:
        head = fh.readline()
        try:
            if json.loads(head).get("config") != config:
                raise InputError(f"{path}: the checkpoint is of another sweep (different "
                                 f"plan, scenario, grid, gains or seeds); remove it or run "
                                 f"without --resume")
        except json.JSONDecodeError:
            raise InputError(f"{path}: not a sweep checkpoint") from None
        for line in fh:
            try:
                chunk = json.loads(line)
            except json.JSONDecodeError:
                break  # a line cut by the interruption: recomputed
            for r in chunk:
                rows[int(r["point"])] = r
    return rows


def run_sweep(task, source_kind: str, source, spec: SweepSpec, *, workers: int | None = None,
              client=None, scheduler: str | None = None, checkpoint: str | os.PathLike | None
              = None, resume: bool = False, source_name: str = "input",
              task_text: str = "", progress: Callable[[int, int], None] | None = None
              ) -> SweepResult:
    """Replay a plan over a sweep of surfaces, gains and seeds.

    Parameters
    ----------
    task : TaskScenario
        Arm, surface, plant and replay settings (and the demonstration for
        ``spec.seeds``).
    source_kind : {"log", "plan"}
    source : DemonstrationLog or ReplayPlan
        The input; a plan cannot sweep ``k_f``, ``k_p`` or the damping (they
        change its design: give the log).
    spec : SweepSpec
    workers : int, optional
        Worker processes (default: every core; 1 = in this process).
    client : distributed.Client, optional
        Run on this Dask cluster.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler, or ``"local"`` for a
        Dask LocalCluster of ``workers`` processes.
    checkpoint : path-like, optional
        File finished chunks are appended to (JSON lines).
    resume : bool
        Reuse the finished points of ``checkpoint`` (same sweep only).
    source_name : str
        Names the input in the result.
    task_text : str
        The task's TOML text (part of the checkpoint's identity).
    progress : callable, optional
        ``progress(done, total)`` after every chunk.

    Returns
    -------
    SweepResult
    """
    t_start = time.perf_counter()
    _check_request(source_kind, spec)
    nominal, g0 = _nominal_settings(task, source_kind, source)
    gain_axes = tuple(SweepAxis(a.name, tuple(sorted(set(a.values) | {g0[a.name]})), a.log)
                      for a in spec.gains)
    spec = dataclasses.replace(spec, gains=gain_axes)
    gain_settings = tuple(grid_points(gain_axes))
    surfaces = (lhs_points(spec.grid, spec.lhs, spec.lhs_seed) if spec.lhs is not None
                else grid_points(spec.grid))
    base_seed = int(task.demonstration.seed)
    seeds = (None,) + tuple(base_seed + k for k in range(1, spec.seeds + 1))
    ctx = _Context(task=task, kind=source_kind, source=source, seeds=seeds,
                   gain_settings=gain_settings, f_high=g0["f_high"], f_low=g0["f_low"])
    meta = _point_table(task, seeds, gain_settings, surfaces, g0, nominal)
    src_hash = hashlib.sha256(repr(_source_digest(source_kind, source)).encode()).hexdigest()
    config = _config_hash(task_text or repr(task), src_hash, spec)
    ck = Path(checkpoint) if checkpoint is not None else None
    done = _open_checkpoint(ck, config, len(meta), resume)
    todo: dict[tuple[int, int], list[int]] = {}
    for m in meta:
        if m["point"] not in done:
            todo.setdefault((m["source"], m["gain_setting"]), []).append(m["point"])
    n_workers = os.cpu_count() or 1 if workers is None else int(workers)
    if n_workers < 1:
        raise InputError(f"--workers: expected a positive integer, got {n_workers}")
    computed, workers_used = 0, 0
    if todo:
        if client is not None or scheduler is not None:
            ex: Any = _Dask(ctx, n_workers, client, scheduler)
        elif n_workers == 1:
            ex = _Serial(ctx)
        else:
            ex = _Pool(ctx, n_workers)
        try:
            computed = _execute(ex, ctx, todo, surfaces, done, ck, len(meta), progress)
        finally:
            ex.close()
        workers_used = ex.workers
    rows = [{**m, **{k: (float(done[m["point"]][k]) if done[m["point"]][k] is not None
                         else float("nan")) for k in METRIC_COLUMNS},
             "error": done[m["point"]].get("error")} for m in meta]
    return SweepResult(rows=rows, spec=spec, variables=[a.name for a in spec.grid],
                       gain_names=[a.name for a in gain_axes], nominal=nominal, task=task,
                       source=source_name, computed=computed,
                       seconds=time.perf_counter() - t_start, workers=workers_used)


def _check_request(source_kind: str, spec: SweepSpec) -> None:
    """Refuse what a sweep cannot do: design gains on a plan, ``--lhs`` without ranges."""
    if source_kind == "plan":
        bad = [a.name for a in spec.gains if a.name in _DESIGN_GAINS]
        if bad:
            raise InputError(f"--gains {','.join(bad)}: these change the plan's design; give "
                             f"the demonstration log instead of a plan")
    if spec.lhs is not None and not spec.grid:
        raise InputError("--lhs: needs --grid ranges to sample")


def _nominal_settings(task, source_kind: str, source) -> tuple[dict[str, float],
                                                                dict[str, float]]:
    """The nominal surface and gains (``nominal``) and the nominal gains alone (``g0``)."""
    env = task.environment
    nominal: dict[str, float] = {"offset": 0.0, "stiffness": float(env.stiffness),
                                 "stiffness_scale": 1.0, "tilt": 0.0,
                                 "friction": float(env.friction)}
    if source_kind == "plan":
        g0 = {"f_high": float(source.f_high), "f_low": float(source.f_low)}
    else:
        g0 = {"f_high": float(task.replay.transition.force_high),
              "f_low": float(task.replay.transition.force_low)}
    g0.update({"k_f": float(task.design.k_f), "k_p": float(task.design.k_p),
               "damping_normal": float(task.replay.damping_normal),
               "damping_tangent": float(task.replay.damping_tangent)})
    nominal.update(g0)
    return nominal, g0


def _point_table(task, seeds, gain_settings, surfaces, g0: dict, nominal: dict
                 ) -> list[dict[str, Any]]:
    """One row of inputs per point: source-major, then gain setting, then surface."""
    meta: list[dict[str, Any]] = []
    for si, sd in enumerate(seeds):
        for gi, g in enumerate(gain_settings):
            for s in surfaces:
                p = _perturbation(task, s)
                meta.append({"point": len(meta), "source": si,
                             "seed": -1 if sd is None else int(sd), "gain_setting": gi,
                             **{k: float(g.get(k, g0[k])) for k in GAIN_VARIABLES},
                             "offset": p.offset, "stiffness": p.stiffness_scale * nominal[
                                 "stiffness"], "stiffness_scale": p.stiffness_scale,
                             "tilt": p.tilt, "friction": nominal["friction"] if p.friction < 0
                             else p.friction})
    return meta


def _open_checkpoint(ck: Path | None, config: str, n_total: int, resume: bool
                     ) -> dict[int, dict]:
    """The finished points of a resumed sweep; (re)writes the checkpoint's header."""
    done: dict[int, dict] = {}
    if ck is None:
        return done
    if resume:
        done = _load_checkpoint(ck, config)
    tmp = ck.with_name(ck.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(json.dumps({"config": config, "points": n_total}) + "\n")
        by = sorted(done)
        for i in range(0, len(by), 64):
            fh.write(json.dumps([done[k] for k in by[i:i + 64]]) + "\n")
    os.replace(tmp, ck)
    return done


def _execute(ex, ctx: _Context, todo: dict[tuple[int, int], list[int]], surfaces: list,
             done: dict[int, dict], ck: Path | None, n_total: int,
             progress: Callable[[int, int], None] | None) -> int:
    """Run the ``todo`` points on ``ex`` in chunks; fills ``done``, returns how many ran."""
    n_todo = sum(len(v) for v in todo.values())
    chunk = max(1, min(25, math.ceil(n_todo / (4 * ex.workers))))
    fh = open(ck, "a", encoding="utf-8") if ck is not None else None
    pending: dict = {}
    computed = 0
    try:
        # plans are designed here, once, and sent to the workers: a worker only
        # replays and evaluates, so its figures cannot depend on where it runs
        for si in sorted({k[0] for k in todo}):
            bundles = ex.share(_build_plans(ctx, si))
            for (s2, gi), pids in sorted(todo.items()):
                if s2 != si:
                    continue
                for i in range(0, len(pids), chunk):
                    part = [(p, surfaces[p % len(surfaces)]) for p in pids[i:i + chunk]]
                    pending[ex.submit(_task_chunk, bundles[gi], part)] = part[0][0]
        while pending:
            finished, _ = ex.wait(set(pending))
            for f in sorted(finished, key=lambda f: pending[f]):
                pending.pop(f)
                res = f.result()
                for r in res:
                    done[int(r["point"])] = r
                computed += len(res)
                if fh is not None:
                    fh.write(json.dumps(res) + "\n")
                    fh.flush()
                if progress is not None:
                    progress(len(done), n_total)
    finally:
        if fh is not None:
            fh.close()
    return computed


def _source_digest(kind: str, source) -> tuple:
    if kind == "plan":
        return ("plan", source.to_json_text())
    return ("log", np.asarray(source.t).tobytes().hex()[:0], hashlib.sha256(
        np.ascontiguousarray(np.column_stack([source.t, source.position, source.force]))
        .tobytes()).hexdigest())


# --------------------------------------------------------------------------- outputs
def sweep_columns(result: SweepResult) -> list[str]:
    """Column order of ``sweep.parquet``.

    Parameters
    ----------
    result : SweepResult

    Returns
    -------
    list of str
    """
    return (["point", "seed", "gain_setting"] + list(GAIN_VARIABLES)
            + ["offset", "stiffness", "stiffness_scale", "tilt", "friction"]
            + list(METRIC_COLUMNS) + ["holds", "error"])


def table(result: SweepResult, criteria: Criteria) -> dict[str, list]:
    """The sweep as columns (``holds`` by ``criteria``).

    Parameters
    ----------
    result : SweepResult
    criteria : Criteria

    Returns
    -------
    dict of str to list
        One list of length ``n_points`` per column of :func:`sweep_columns`
        (SI units: m, N/m, deg, N, s).
    """
    cols = sweep_columns(result)
    out: dict[str, list] = {c: [] for c in cols}
    for r in result.rows:
        for c in cols:
            out[c].append(criteria.holds(r) if c == "holds" else r[c])
    return out


def write_parquet(result: SweepResult, criteria: Criteria, path: str | os.PathLike) -> Path:
    """Write ``sweep.parquet`` (one row per replay), atomically.

    Parameters
    ----------
    result : SweepResult
    criteria : Criteria
        Decides the ``holds`` column.
    path : str or path-like

    Returns
    -------
    Path
        Columns of :func:`sweep_columns`: int64 ``point``, ``seed`` (-1 = the
        input), ``gain_setting``; bool ``holds``; string ``error`` (null when
        the point succeeded); float64 otherwise.
    """
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    from impedance_pbd._io import atomic_write_bytes

    cols = table(result, criteria)
    types = {"point": pa.int64(), "seed": pa.int64(), "gain_setting": pa.int64(),
             "holds": pa.bool_(), "error": pa.string()}
    arrays = {c: pa.array(v, type=types.get(c, pa.float64())) for c, v in cols.items()}
    tbl = pa.table(arrays)
    buf = io.BytesIO()
    pq.write_table(tbl, buf, compression="zstd")
    return atomic_write_bytes(path, buf.getvalue())


def _interval(values: list[float], ok: list[bool], v0: float) -> tuple[float | None, float | None]:
    """Contiguous range of grid values around the one nearest ``v0`` where ``ok``."""
    order = np.argsort(values)
    v = np.asarray(values, float)[order]
    k = np.asarray(ok, bool)[order]
    i0 = int(np.argmin(np.abs(v - v0)))
    if not k[i0]:
        return None, None
    lo = hi = i0
    while lo > 0 and k[lo - 1]:
        lo -= 1
    while hi < v.size - 1 and k[hi + 1]:
        hi += 1
    return float(v[lo]), float(v[hi])


def _fmt_gain(name: str, v: float) -> str:
    return f"{v:g} {GAIN_VARIABLES[name]}"


def summarize_sweep(result: SweepResult, criteria: Criteria) -> dict[str, Any]:
    """The content of ``sweep.json``.

    The region where the task holds is given (for the nominal gains, every
    seed) as the fraction of swept surfaces that hold, per surface variable
    the range of holding values, and on a full grid the interval through the
    nominal point (the other variables at their values nearest the nominal);
    per gain setting the fraction of surfaces that hold; and a "what to
    change" line when a neighbouring gain setting (one grid step along one
    gain) holds on more surfaces than the nominal one.

    Parameters
    ----------
    result : SweepResult
    criteria : Criteria

    Returns
    -------
    dict
        JSON-able; SI units (offset m, stiffness N/m, tilt deg).
    """
    rows = result.rows
    holds = [criteria.holds(r) for r in rows]
    nom = result.nominal
    gains = result.spec.gains
    g_nom = {a.name: nom[a.name] for a in gains}
    settings = grid_points(gains)
    nominal_gi = next((i for i, g in enumerate(settings) if g == g_nom), 0)

    def frac(gi: int) -> float:
        sel = [h for r, h in zip(rows, holds, strict=True) if r["gain_setting"] == gi]
        return float(np.mean(sel)) if sel else float("nan")

    per_setting = [{"gains": g, "holds_fraction": frac(i),
                    "points": sum(1 for r in rows if r["gain_setting"] == i)}
                   for i, g in enumerate(settings)]
    nsel = [(r, h) for r, h in zip(rows, holds, strict=True) if r["gain_setting"] == nominal_gi]
    variables: dict[str, Any] = {}
    full_grid = result.spec.lhs is None
    for a in result.spec.grid:
        name = a.name
        vals = [r[name] for r, h in nsel if h]
        d: dict[str, Any] = {"unit": PERTURBATION_VARIABLES[name], "nominal": nom[name],
                             "swept": [a.lo, a.hi],
                             "holding_range": [min(vals), max(vals)] if vals else None}
        if full_grid:
            others = {b.name: b.values[int(np.argmin(np.abs(np.asarray(b.values) - nom[b.name])))]
                      for b in result.spec.grid if b.name != name}
            sel = [(r, h) for r, h in nsel if all(r[k] == v for k, v in others.items())]
            vs = sorted({r[name] for r, _ in sel})
            ok = [all(h for r, h in sel if r[name] == v) for v in vs]
            lo, hi = _interval(vs, ok, nom[name]) if vs else (None, None)
            d["through_nominal"] = None if lo is None else [lo, hi]
        variables[name] = d
    base = frac(nominal_gi)
    line = None
    if gains:
        best = None
        for a in gains:
            vals = list(a.values)
            i = vals.index(g_nom[a.name])
            for j in (i - 1, i + 1):
                if 0 <= j < len(vals):
                    g = dict(g_nom)
                    g[a.name] = vals[j]
                    gi = settings.index(g)
                    f = frac(gi)
                    if f > base and (best is None or f > best[0]):
                        best = (f, a.name, vals[j])
        if best is None:
            line = (f"keep the gains: no neighbouring gain setting holds on more of the swept "
                    f"surfaces than the nominal one ({base * 100:.0f} %)")
        else:
            f, name, v = best
            verb = "raise" if v > g_nom[name] else "lower"
            line = (f"{verb} {name} from {_fmt_gain(name, g_nom[name])} to "
                    f"{_fmt_gain(name, v)}: the task then holds on {f * 100:.0f} % of the "
                    f"swept surfaces instead of {base * 100:.0f} %")
    failed = [{"point": r["point"], "error": r["error"]} for r in rows if r["error"]]
    return {
        "format": "impedance-pbd sweep", "version": 1,
        "task": result.task.name, "source": result.source,
        "points": len(rows), "failed_points": len(failed), "failures": failed[:50],
        "criteria": dataclasses.asdict(criteria), "criteria_text": criteria.describe(),
        "sampling": "latin-hypercube" if result.spec.lhs is not None else "grid",
        "spec": result.spec.to_dict(), "seeds": sorted({r["seed"] for r in rows}),
        "nominal": nom,
        "region": {"holds_fraction": base, "surfaces": len(nsel), "variables": variables},
        "gain_settings": per_setting, "what_to_change": line,
        "holds_fraction_all": float(np.mean(holds)) if holds else float("nan"),
        "units": {"offset": "m", "stiffness": "N/m", "tilt": "deg", "force": "N",
                  "position": "m"},
    }
