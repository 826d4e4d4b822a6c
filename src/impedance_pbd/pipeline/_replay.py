"""Replay a plan in simulation with Cartesian impedance control and
contact-transition control (thesis sections 4.3, 6.3.2).

The plan's setpoint (100 Hz) is interpolated linearly to the 1 kHz controller
rate; the link-side reference for the feed-forward terms follows from the
kinematics along the controlled axes.  The gains switch between the plan's
free and constrained sets by the measured-force hysteresis, smoothed by the
filter (5.1); the constrained set follows the plan's per-sample design (one
design per contact segment).
"""

from __future__ import annotations

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.contact import Environment
from impedance_pbd.control import ControllerConfig, ImpedanceGains, Transition
from impedance_pbd.defaults import IK_TOLERANCE, SAMPLE_TIME
from impedance_pbd.errors import InputError
from impedance_pbd.pipeline._build import on_workspace
from impedance_pbd.pipeline._plan import ReplayPlan
from impedance_pbd.robots import Robot
from impedance_pbd.simulation import (
    FlexibleJointPlant,
    GainSchedule,
    InitialState,
    ReferenceInputs,
    SimResult,
    SimulationSetup,
    motor_side_reference,
    simulate,
    track_cartesian,
)

__all__ = ["replay", "replay_inputs", "upsample_plan", "check_torque_limits",
           "check_plan_reach"]

_NAMES = AXIS_NAMES


def upsample_plan(plan: ReplayPlan, time_step: float, tail: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                             np.ndarray, np.ndarray, np.ndarray]:
    """Resample the plan onto a ``time_step`` grid.

    The setpoint and its velocity are interpolated linearly; the stiffness,
    damping and phase are held.

    Parameters
    ----------
    plan : ReplayPlan
    time_step : float
        s.
    tail : float
        Extra time held at the last setpoint, s.

    Returns
    -------
    t (n,), setpoint (n, 3), velocity (n, 3), stiffness (n, 3, 3),
    damping (n, 3, 3), phase (n,)
    """
    t0, t1 = float(plan.t[0]), float(plan.t[-1]) + tail
    n = int(round((t1 - t0) / time_step)) + 1
    t = t0 + np.arange(n) * time_step
    tc = np.clip(t, plan.t[0], plan.t[-1])

    def interp(a):
        a2 = a.reshape(len(plan.t), -1)
        out = np.column_stack([np.interp(tc, plan.t, a2[:, j]) for j in range(a2.shape[1])])
        return out.reshape((n,) + a.shape[1:])

    vel = interp(plan.setpoint_velocity)
    vel[t > plan.t[-1]] = 0.0
    # the gain schedule and the phase are held (zero-order hold), so that every
    # constrained sample carries its segment's design exactly, never a blend
    idx = np.clip(np.searchsorted(plan.t, t, side="right") - 1, 0, len(plan.t) - 1)
    return (t, interp(plan.setpoint), vel, plan.stiffness[idx], plan.damping[idx],
            plan.phase[idx])


def check_plan_reach(plan: ReplayPlan, robot: Robot, where: str = "plan") -> None:
    """Every setpoint of the plan within the arm's reach (``plan`` and ``replay`` alike).

    The arm reaches the disk of radius ``robot.workspace_radius`` in the plane
    of the controlled axes (the third coordinate follows from the
    kinematics); a setpoint on or beyond its rim is out of reach.

    Parameters
    ----------
    plan : ReplayPlan
    robot : Robot
        The arm the plan is for.
    where : str
        Names the plan's source (the log) in the message.

    Raises
    ------
    InputError
        Naming the first setpoint out of reach (time, position, distance), the
        reach and how many setpoints are out of it.
    """
    axes = list(plan.controlled_axes)
    sp = np.asarray(plan.setpoint, dtype=float)
    r = np.sqrt(np.sum(sp[:, axes] ** 2, axis=1))
    reach = float(robot.workspace_radius)
    bad = np.flatnonzero(~(r < reach))
    if bad.size:
        k = int(bad[0])
        plane = "".join(_NAMES[i] for i in axes)
        raise InputError(f"{where}: the plan's setpoint at t = {float(plan.t[k]):.3f} s "
                         f"{np.round(sp[k], 4).tolist()} m lies {float(r[k]):.4g} m from the "
                         f"base in the {plane} plane, beyond the {robot.name} arm's reach "
                         f"({reach:.4g} m); {bad.size} of {r.size} setpoints are out of reach")


def check_torque_limits(robot: Robot, plant: FlexibleJointPlant, plan: ReplayPlan,
                        q_path: np.ndarray, position_demo: np.ndarray | None = None
                        ) -> list[str]:
    """Warn where the plan's static command would exceed the motor torque limits.

    The static motor torque needed to hold the constrained setpoint against the
    surface is ``g(q) + J(q)^T K_x (x_ref - x)`` with ``x`` the demonstrated
    position; the function returns one warning line per joint whose largest
    demand exceeds ``plant.torque_limit``.

    Parameters
    ----------
    robot : Robot
    plant : FlexibleJointPlant
    plan : ReplayPlan
    q_path : array, shape (n_plan, 2)
        Link configuration along the plan (rad).
    position_demo : array, shape (n_plan, 3), optional
        Demonstrated positions at the plan's samples (m); default: the
        setpoint's projection onto the contact surfaces.
    """
    limit = np.asarray(plant.torque_limit, dtype=float)
    if not np.any(np.isfinite(limit)):
        return []
    tau_max = np.zeros(2)
    for k in range(len(plan.t)):
        q = q_path[k]
        x = robot.forward_kinematics(q) if position_demo is None else position_demo[k]
        f = plan.stiffness[k] @ (plan.setpoint[k] - x)
        tau = robot.gravity(q) + robot.jacobian(q).T @ f
        tau_max = np.maximum(tau_max, np.abs(tau))
    return [f"joint {j + 1}: the plan commands up to {tau_max[j]:.3g} N m, beyond the motor "
            f"torque limit {limit[j]:.3g} N m" for j in range(2) if tau_max[j] > limit[j]]


def replay_inputs(plan: ReplayPlan, robot: Robot, environment: Environment,
                  plant: FlexibleJointPlant | None = None, time_step: float = SAMPLE_TIME,
                  timing: str = "sampled", omega_n: float = Transition.omega_n,
                  zeta: float = Transition.zeta, tail: float = 1.0
                  ) -> tuple[SimulationSetup, InitialState, ReferenceInputs]:
    """The simulation inputs of :func:`replay` (arguments as there).

    Only the returned setup depends on ``environment``: a sweep over surfaces
    builds the references once and replaces the setup's environment.

    Returns
    -------
    (SimulationSetup, InitialState, ReferenceInputs)
    """
    if plan.robot != robot.name:
        raise InputError(f"plan was made for the {plan.robot!r} arm, not {robot.name!r}")
    check_plan_reach(plan, robot)
    axes = tuple(_NAMES[i] for i in plan.controlled_axes)
    t, x, xd, K, D, phase_k = upsample_plan(plan, time_step, tail)
    n = t.size
    xdd = np.zeros_like(xd)  # no acceleration feed-forward from a 100 Hz plan
    q_start = robot.inverse_kinematics(
        on_workspace(robot, x[0], plan.controlled_axes, "plan setpoint"), branch=1,
        tol=IK_TOLERANCE)
    lr = track_cartesian(robot, x, xd, xdd, axes, q_start)
    theta, thetad, thetadd = motor_side_reference(robot, lr.q, lr.qd, lr.qdd)
    fg, cg = plan.free_gains, plan.constrained_gains
    free = ImpedanceGains(stiffness_x=fg.stiffness, damping_x=fg.damping,
                          inertia_scaling=fg.inertia_scaling)  # type: ignore[arg-type]
    con = ImpedanceGains(stiffness_x=cg.stiffness, damping_x=cg.damping,
                         inertia_scaling=cg.inertia_scaling)  # type: ignore[arg-type]
    # per-sample constrained design (one per contact segment): constrained samples of the
    # plan carry their segment's design; free samples carry the nearest contact design
    Kc = np.repeat(cg.stiffness[None], n, axis=0)
    Dc = np.repeat(cg.damping[None], n, axis=0)
    if np.any(phase_k == 1):
        on = np.flatnonzero(phase_k == 1)
        nearest = on[np.clip(np.searchsorted(on, np.arange(n)), 0, on.size - 1)]
        Kc, Dc = K[nearest], D[nearest]
    ctrl = ControllerConfig(
        law="cartesian", gravity="motor", error_at="link", axes=axes, free=free,
        constrained=con,
        transition=Transition(plan.f_high, plan.f_low, omega_n, zeta),
        timing=timing, sample_time=time_step)
    setup = SimulationSetup(robot=robot, controller=ctrl, environment=environment,
                            plant=plant or FlexibleJointPlant(), time_step=time_step)
    refs = ReferenceInputs(
        t=t, x=lr.x, xd=lr.xd, theta=theta, thetad=thetad, thetadd=thetadd,
        constrained_schedule=GainSchedule(stiffness_x=Kc, damping_x=Dc))
    return setup, InitialState(q=lr.q[0]), refs


def replay(
    plan: ReplayPlan,
    robot: Robot,
    environment: Environment,
    plant: FlexibleJointPlant | None = None,
    time_step: float = SAMPLE_TIME,
    timing: str = "sampled",
    omega_n: float = Transition.omega_n,
    zeta: float = Transition.zeta,
    tail: float = 1.0,
    metadata: dict | None = None,
) -> SimResult:
    """Replay ``plan`` on ``robot`` against ``environment``.

    Parameters
    ----------
    plan : ReplayPlan
    robot : Robot
        Must be the plan's arm.
    environment : Environment
        The surface to replay on (the demonstrated one or a perturbed one).
    plant : FlexibleJointPlant, optional
    time_step : float
        Integration step and controller period, s.
    timing : str
        ``"sampled"`` (1 kHz zero-order hold, the default for replay) or
        ``"continuous"``.
    omega_n, zeta : float
        Gain filter (5.1).
    tail : float
        Time simulated after the plan's end, s.
    metadata : dict, optional
        Stored in the result.

    Returns
    -------
    SimResult
    """
    setup, initial, refs = replay_inputs(plan, robot, environment, plant, time_step, timing,
                                         omega_n, zeta, tail)
    return simulate(setup, initial, refs, metadata=metadata or {})

