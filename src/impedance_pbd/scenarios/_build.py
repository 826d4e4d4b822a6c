"""Scenario -> simulator inputs, and the scenario runner."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.contact import CoulombFriction, Environment, HuntCrossley, KelvinVoigt, Plane
from impedance_pbd.control import ControllerConfig, ImpedanceGains, Transition
from impedance_pbd.errors import InputError
from impedance_pbd.robots import get_robot
from impedance_pbd.scenarios._schema import EnvironmentSpec, GainSpec, PlantSpec, Scenario
from impedance_pbd.simulation import (
    FlexibleJointPlant,
    HandGuide,
    InitialState,
    ReferenceInputs,
    SimResult,
    SimulationSetup,
    motor_side_reference,
    simulate,
    track_cartesian,
)
from impedance_pbd.trajectory import point_to_point

__all__ = ["build_simulation", "simulate_scenario", "time_grid", "cartesian_gain",
           "robot_from_spec", "plant_from_spec", "environment_from_spec", "controlled_axes",
           "summarize_simulation"]


def time_grid(duration: float, time_step: float) -> np.ndarray:
    """``0, dt, ..., duration`` (duration rounded to whole steps), s.

    Parameters
    ----------
    duration : float
        s.
    time_step : float
        s.
    """
    n = int(round(duration / time_step)) + 1
    return np.arange(n, dtype=np.float64) * time_step


def cartesian_gain(value, axes, name: str) -> np.ndarray:
    """K_x or D_x (3, 3) from a scenario value.

    A number is isotropic over ``axes``; a list of ``len(axes)`` numbers is the
    diagonal over ``axes`` (a list of 3 the full diagonal); a nested list is the
    full matrix.  Entries of uncontrolled axes are masked by the controller.
    """
    a = np.asarray(value, dtype=np.float64)
    idx = [AXIS_NAMES.index(s) for s in axes]
    if a.ndim == 0:
        m = np.zeros((3, 3))
        m[idx, idx] = float(a)
        return m
    if a.ndim == 1:
        m = np.zeros((3, 3))
        if a.shape[0] == len(idx):
            m[idx, idx] = a
            return m
        if a.shape[0] == 3:
            return np.diag(a)
        raise InputError(f"{name}: expected {len(idx)} numbers (one per controlled axis "
                         f"{list(axes)}) or 3, got {a.shape[0]}")
    if a.shape != (3, 3):
        raise InputError(f"{name}: expected a 3x3 matrix, got shape {a.shape}")
    return a


def _gains(spec: GainSpec, axes, robot, where: str) -> ImpedanceGains:
    b = robot.rotor_inertia if spec.inertia_scaling is None else spec.inertia_scaling
    B = np.asarray(robot.rotor_inertia, dtype=np.float64)
    if np.any(np.asarray(b) > B * (1.0 + 1e-12)):
        raise InputError(f"{where} inertia_scaling: expected 0 < B_theta <= B = {B.tolist()} "
                         f"(4.9), got {list(b)}")
    try:
        return ImpedanceGains(
            stiffness_x=cartesian_gain(spec.stiffness, axes, "stiffness"),
            damping_x=cartesian_gain(spec.damping, axes, "damping"),
            stiffness_theta=np.asarray(spec.joint_stiffness, dtype=np.float64),
            damping_theta=np.asarray(spec.joint_damping, dtype=np.float64),
            inertia_scaling=np.asarray(b, dtype=np.float64))
    except InputError as exc:
        raise InputError(f"{where} {exc}") from None


def robot_from_spec(name: str, plant: PlantSpec, gravity=None):
    """The named arm with the ``[plant]`` joint stiffness / rotor inertia overrides.

    Parameters
    ----------
    name : str
        ``"simulation"`` or ``"laboratory"``.
    plant : PlantSpec
    gravity : sequence of 3 float, optional
        Gravity vector in the base frame, m/s^2 (default: the arm's).
    """
    robot = get_robot(name)
    changes: dict[str, Any] = {}
    if gravity is not None:
        changes["gravity_vector"] = tuple(float(v) for v in gravity)
    if plant.joint_stiffness is not None:
        changes["joint_stiffness"] = np.asarray(plant.joint_stiffness, dtype=np.float64)
    if plant.rotor_inertia is not None:
        changes["rotor_inertia"] = np.asarray(plant.rotor_inertia, dtype=np.float64)
    # the concrete arms are frozen dataclasses (the Robot base class is not)
    return dataclasses.replace(robot, **changes) if changes else robot  # type: ignore[type-var]


def _robot(sc: Scenario):
    return robot_from_spec(sc.scenario.robot, sc.plant)


def plant_from_spec(pl: PlantSpec) -> FlexibleJointPlant:
    """Joint damping, motor friction and torque limits of a ``[plant]`` table.

    Parameters
    ----------
    pl : PlantSpec
    """
    return pl.plant()


def environment_from_spec(e: EnvironmentSpec | None, offset: float = 0.0, normal=None,
                          stiffness_scale: float = 1.0, friction: float | None = None
                          ) -> Environment:
    """The surface of an ``[environment]`` table, optionally changed.

    Parameters
    ----------
    e : EnvironmentSpec or None
        ``None`` or model ``"none"`` is free space.
    offset : float
        Move the plane along its outward normal, m.
    normal : array, shape (3,), optional
        Replace the normal (after the offset), e.g. a tilted one.
    stiffness_scale : float
        Scale stiffness and damping.
    friction : float, optional
        Replace the Coulomb coefficient.
    """
    if e is None or e.model == "none":
        return Environment(law=None)
    k, b = e.stiffness * stiffness_scale, e.damping * stiffness_scale
    law: KelvinVoigt | HuntCrossley
    if e.model == "kelvin-voigt":
        law = KelvinVoigt(k, b, e.unilateral)
    else:
        law = HuntCrossley(k, b, e.exponent, e.unilateral)
    n0 = np.asarray(e.normal, dtype=np.float64)
    n0 = n0 / np.linalg.norm(n0)
    point = np.asarray(e.point, dtype=np.float64)
    if offset:
        point = point + offset * n0
    n = np.asarray(e.normal if normal is None else normal, dtype=np.float64)
    mu = e.friction if friction is None else friction
    return Environment(Plane(point, n), law, CoulombFriction(mu, e.friction_velocity))


def _environment(sc: Scenario) -> Environment:
    return environment_from_spec(sc.environment)


def _controller(sc: Scenario, robot) -> ControllerConfig:
    c = sc.controller
    free = _gains(c.free, c.axes, robot, f"{sc.source}: [controller.free]")
    con = (None if c.constrained is None
           else _gains(c.constrained, c.axes, robot, f"{sc.source}: [controller.constrained]"))
    tr = (None if c.transition is None
          else Transition(c.transition.force_high, c.transition.force_low,
                          c.transition.omega_n, c.transition.zeta))
    return ControllerConfig(law=c.law, gravity=c.gravity, gravity_iterations=c.gravity_iterations,
                            gravity_solver=c.gravity_solver, error_at=c.error_at, axes=c.axes,
                            free=free, constrained=con,
                            transition=tr, timing=c.timing, sample_time=c.sample_time)


def _steps(t, initial, steps, shape, omega_n, zeta):
    """Position, velocity, acceleration (n, d) of step setpoints."""
    initial = np.asarray(initial, dtype=np.float64)
    n, d = t.shape[0], initial.shape[0]
    if not steps:
        return np.tile(initial, (n, 1)), np.zeros((n, d)), np.zeros((n, d))
    times = np.array([s.time for s in steps])
    values = np.array([s.value for s in steps], dtype=np.float64)
    if shape == "step":
        pos = np.tile(initial, (n, 1))
        for tk, v in zip(times, values, strict=True):
            pos[t >= tk - 1e-12] = v
        return pos, np.zeros((n, d)), np.zeros((n, d))
    omegas = [omega_n if s.omega_n is None else s.omega_n for s in steps]
    if all(w == omegas[0] for w in omegas):
        tr = point_to_point(t, times, values, initial, omega_n=omegas[0], zeta=zeta)
        return tr.position, tr.velocity, tr.acceleration
    # Steps with their own filter speed: the filter is linear, so the response
    # is the sum of the responses to each step's increment (superposition).
    pos, vel, acc = np.tile(initial, (n, 1)), np.zeros((n, d)), np.zeros((n, d))
    prev = initial
    for tk, v, w in zip(times, values, omegas, strict=True):
        tr = point_to_point(t, [tk], [v - prev], np.zeros(d), omega_n=w, zeta=zeta)
        pos += tr.position
        vel += tr.velocity
        acc += tr.acceleration
        prev = v
    return pos, vel, acc


def build_simulation(sc: Scenario) -> tuple[SimulationSetup, InitialState, ReferenceInputs]:
    """The simulator inputs of a scenario.

    Returns
    -------
    (SimulationSetup, InitialState, ReferenceInputs)
    """
    robot = _robot(sc)
    ctrl = _controller(sc, robot)
    plant = plant_from_spec(sc.plant)
    hand = None
    if sc.hand is not None:
        hand = HandGuide(np.asarray(sc.hand.stiffness, dtype=np.float64),
                         np.asarray(sc.hand.damping, dtype=np.float64))
    setup = SimulationSetup(robot=robot, controller=ctrl, environment=_environment(sc),
                            plant=plant, hand=hand, time_step=sc.scenario.time_step)
    q0 = np.asarray(sc.initial.q, dtype=np.float64)
    init = InitialState(q=q0, qd=np.asarray(sc.initial.qd), thetad=np.asarray(sc.initial.thetad),
                        theta=None if sc.initial.theta is None else np.asarray(sc.initial.theta),
                        phase=sc.initial.phase)
    t = time_grid(sc.scenario.duration, sc.scenario.time_step)
    rs = sc.reference
    x0 = robot.forward_kinematics(q0)
    if rs.space == "joint":
        start = q0 if rs.initial is None else np.asarray(rs.initial, dtype=np.float64)
        qd_, qdd_, qddd_ = _steps(t, start, rs.step, rs.shape, rs.omega_n, rs.zeta)
        theta, thetad, thetadd = motor_side_reference(robot, qd_, qdd_, qddd_,
                                                      offset=rs.motor_offset)
        q_ref = qd_
        x_ref = np.array([robot.forward_kinematics(q) for q in qd_])
        xd_ref = np.array([robot.jacobian(q) @ w for q, w in zip(qd_, qdd_, strict=True)])
    else:
        idx = [AXIS_NAMES.index(a) for a in rs.axes]
        start = x0[idx] if rs.initial is None else np.asarray(rs.initial, dtype=np.float64)
        p, v, a = _steps(t, start, rs.step, rs.shape, rs.omega_n, rs.zeta)
        P, V, A = (np.zeros((t.shape[0], 3)) for _ in range(3))
        P[:, idx], V[:, idx], A[:, idx] = p, v, a
        try:
            lr = track_cartesian(robot, P, V, A, rs.axes, q0)
        except InputError as exc:
            raise InputError(f"{sc.source}: [reference] {exc}") from None
        x_ref, xd_ref, q_ref = lr.x, lr.xd, lr.q
        offset = rs.motor_offset and ctrl.error_at != "motor"
        theta, thetad, thetadd = motor_side_reference(robot, lr.q, lr.qd, lr.qdd, offset=offset)
    hp = hv = None
    if sc.hand is not None:
        hp, hv, _ = _steps(t, x0, sc.hand.step, "point-to-point", sc.hand.omega_n,
                           sc.hand.zeta)
    refs = ReferenceInputs(t=t, x=x_ref, xd=xd_ref, theta=theta, thetad=thetad,
                           thetadd=thetadd, hand_position=hp, hand_velocity=hv, q=q_ref)
    return setup, init, refs


def simulate_scenario(sc: Scenario) -> SimResult:
    """Simulate a parsed scenario with the compiled simulator."""
    setup, init, refs = build_simulation(sc)
    return simulate(setup, init, refs, metadata={"scenario": sc.name,
                                                 "description": sc.scenario.description})


def controlled_axes(sc: Scenario) -> tuple[str, ...]:
    """The Cartesian axes with a meaningful reference in a scenario.

    The Cartesian law controls ``[controller] axes`` only (the others have no
    reference, and their "error" is just the position); the joint-space laws
    track a full link trajectory, so every axis has one.
    """
    return tuple(sc.controller.axes) if sc.controller.law == "cartesian" else tuple(AXIS_NAMES)


def summarize_simulation(result: SimResult, axes: tuple[str, ...] = tuple(AXIS_NAMES)) -> dict:
    """Key figures of a simulation: ``summary.json`` of ``impedance-pbd simulate``.

    (The task pipeline's ``summary.json`` is :func:`impedance_pbd.pipeline.summarize`.)

    Parameters
    ----------
    result : SimResult
    axes : sequence of {"x", "y", "z"}
        The controlled axes (:func:`controlled_axes`).

    Returns
    -------
    dict
        JSON-able via :func:`impedance_pbd._io.to_jsonable`; SI units.
        ``max_abs_position_error_m`` and ``final_position_error_m`` have all three
        components; ``controlled_axes`` says which of them the controller tracks.
    """
    e = result.x - result.x_ref
    out = {
        "scenario": result.metadata.get("scenario"),
        "controlled_axes": list(axes),
        "samples": result.n_samples,
        "duration_s": float(result.t[-1] - result.t[0]),
        "max_abs_position_error_m": np.abs(e).max(0),
        "final_position_error_m": e[-1],
        "final_position_m": result.x[-1],
        "final_force_on_environment_N": result.force[-1],
        "max_normal_force_N": float(result.normal_force.max()),
        "contact_intervals_s": [list(v) for v in result.contact_intervals(0.0)],
        "max_abs_motor_torque_Nm": np.abs(result.motor_torque).max(0),
        "metadata": result.metadata,
    }
    if np.any(result.q_ref != 0):
        out["max_abs_joint_error_rad"] = np.abs(result.q - result.q_ref).max(0)
    return out
