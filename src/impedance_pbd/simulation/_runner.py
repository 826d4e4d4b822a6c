"""The closed-loop runner: validate inputs, pack them for the kernel, unpack the result."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd.contact import Environment
from impedance_pbd.control._gains import ControllerConfig, ImpedanceGains
from impedance_pbd.control._layouts import GAIN, GAIN_NPARAM, REF, REF_NPARAM
from impedance_pbd.defaults import SAMPLE_TIME
from impedance_pbd.errors import InputError
from impedance_pbd.robots import Robot, SimulationArm
from impedance_pbd.simulation._plant import FlexibleJointPlant, HandGuide
from impedance_pbd.simulation._result import SimResult

__all__ = ["SimulationSetup", "InitialState", "GainSchedule", "ReferenceInputs", "simulate",
           "pack_inputs", "simulate_packed", "static_motor_position"]


@dataclass(frozen=True)
class SimulationSetup:
    """Everything but the initial state and the references.

    Attributes
    ----------
    robot : Robot
        Arm model; carries K and B (use ``dataclasses.replace`` to change them).
    controller : ControllerConfig
    environment : Environment
        ``Environment(law=None)`` is free space.
    plant : FlexibleJointPlant
        Joint damping, motor friction, torque limits (all off by default).
    hand : HandGuide or None
        Spring-damper pulling the tip toward ``ReferenceInputs.hand_position``.
    time_step : float
        Fixed integration step, s (1 ms in the thesis).
    """

    robot: Robot = field(default_factory=SimulationArm)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    environment: Environment = field(default_factory=lambda: Environment(law=None))
    plant: FlexibleJointPlant = field(default_factory=FlexibleJointPlant)
    hand: HandGuide | None = None
    time_step: float = SAMPLE_TIME  # s

    def __post_init__(self) -> None:
        h = float(self.time_step)
        if not math.isfinite(h) or h <= 0.0:
            raise InputError(f"time_step: expected a number > 0, got {self.time_step!r}")
        b = np.asarray(self.robot.rotor_inertia, dtype=np.float64)
        for name, g in (("free", self.controller.free),
                        ("constrained", self.controller.constrained)):
            if g is not None and np.any(g.inertia_scaling > b * (1.0 + 1e-12)):
                raise InputError(f"controller {name} inertia_scaling: expected 0 < B_theta <= B "
                                 f"= {b.tolist()} (4.9), got {g.inertia_scaling.tolist()}")


@dataclass(frozen=True)
class InitialState:
    """Initial state.  ``theta=None`` puts the motors at the static free-space
    equilibrium ``theta = h(q) = q + K^{-1} g(q)`` (4.14).

    Attributes
    ----------
    q, qd : array, shape (2,)  rad, rad/s
    theta, thetad : array, shape (2,) or None  rad, rad/s
    phase : int
        Initial hysteresis state Q (the gain filter starts at rest at Q).
    """

    q: np.ndarray
    qd: np.ndarray = field(default_factory=lambda: np.zeros(2))
    theta: np.ndarray | None = None
    thetad: np.ndarray = field(default_factory=lambda: np.zeros(2))
    phase: int = 0


@dataclass(frozen=True)
class GainSchedule:
    """Per-sample gains (any field None = the controller's constant value).

    Attributes
    ----------
    stiffness_x, damping_x : array, shape (n_samples, 3, 3) or None
        K_x(t) (N/m), D_x(t) (N s/m); restricted to the controlled axes.
    stiffness_theta, damping_theta : array, shape (n_samples, 2, 2) or None
    inertia_scaling : array, shape (n_samples, 2) or None
    """

    stiffness_x: np.ndarray | None = None
    damping_x: np.ndarray | None = None
    stiffness_theta: np.ndarray | None = None
    damping_theta: np.ndarray | None = None
    inertia_scaling: np.ndarray | None = None

    def flat(self, base: ImpedanceGains, n: int, axes: Iterable[str], name: str) -> np.ndarray:
        """(n, GAIN_NPARAM) gains: the schedule over ``base`` (masked to ``axes``)."""
        from impedance_pbd.control._gains import axis_mask

        P = axis_mask(axes)
        out = np.tile(base.masked(axes).flat(), (n, 1))
        for fld, key, shape, mask in (("stiffness_x", "K_x", (3, 3), True),
                                      ("damping_x", "D_x", (3, 3), True),
                                      ("stiffness_theta", "K_theta", (2, 2), False),
                                      ("damping_theta", "D_theta", (2, 2), False),
                                      ("inertia_scaling", "B_theta", (2,), False)):
            v = getattr(self, fld)
            if v is None:
                continue
            a = np.asarray(v, dtype=np.float64)
            if a.shape != (n, *shape) or not np.all(np.isfinite(a)):
                raise InputError(f"{name}.{fld}: expected finite values of shape "
                                 f"({n}, {', '.join(map(str, shape))}), got {a.shape}")
            if fld == "inertia_scaling" and np.any(a <= 0):
                raise InputError(f"{name}.inertia_scaling: expected values > 0")
            if mask:
                a = P @ a @ P
            out[:, GAIN.slice(key)] = a.reshape(n, -1)
        return out


@dataclass(frozen=True)
class ReferenceInputs:
    """Reference signals on the integration grid (missing ones are zero).

    Continuous controllers see them linearly interpolated at the integrator's
    stage times; sampled controllers hold them between samples.

    Attributes
    ----------
    t : array, shape (n_samples,)
        Uniform grid with spacing ``SimulationSetup.time_step``, s.
    x, xd : array, shape (n_samples, 3) or None
        Cartesian reference (m, m/s).
    theta, thetad, thetadd : array, shape (n_samples, 2) or None
        Motor-side reference (rad, rad/s, rad/s^2); the joint laws track it,
        every law uses ``thetadd`` as acceleration feed-forward ``B_th thetadd``.
    hand_position, hand_velocity : array, shape (n_samples, 3) or None
        Path of the virtual hand x_h(t) (m, m/s).
    schedule, constrained_schedule : GainSchedule or None
        Time-varying free / constrained gains.
    q : array, shape (n_samples, 2) or None
        Desired link trajectory q_d, rad (recorded in the result only).
    """

    t: np.ndarray
    x: np.ndarray | None = None
    xd: np.ndarray | None = None
    theta: np.ndarray | None = None
    thetad: np.ndarray | None = None
    thetadd: np.ndarray | None = None
    hand_position: np.ndarray | None = None
    hand_velocity: np.ndarray | None = None
    schedule: GainSchedule | None = None
    constrained_schedule: GainSchedule | None = None
    q: np.ndarray | None = None


def _series(name: str, value, n: int, d: int) -> np.ndarray:
    if value is None:
        return np.zeros((n, d))
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (n, d):
        raise InputError(f"references.{name}: expected shape ({n}, {d}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        k = int(np.nonzero(~np.all(np.isfinite(a), axis=1))[0][0])
        raise InputError(f"references.{name}: non-finite value at sample {k}")
    return a


def _vec2(name: str, value) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64).reshape(-1)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise InputError(f"initial {name}: expected 2 finite numbers, got {value!r}")
    return a


def static_motor_position(robot: Robot, q: np.ndarray) -> np.ndarray:
    """``theta = h(q) = q + K^{-1} g(q)`` (4.14), rad.

    Parameters
    ----------
    robot : Robot
    q : array, shape (2,)
        Link position, rad.
    """
    q = np.asarray(q, dtype=np.float64)
    return q + robot.gravity(q) / np.asarray(robot.joint_stiffness, dtype=np.float64)


def pack_inputs(setup: SimulationSetup, initial: InitialState, refs: ReferenceInputs):
    """Validate and pack everything into the kernel's flat float64 arrays.

    Returns
    -------
    dict with keys ``arm, prm, plant, env, ctrl, gains, refs, y0, dt, n``.
    """
    t = np.asarray(refs.t, dtype=np.float64)
    if t.ndim != 1 or t.shape[0] < 2 or not np.all(np.isfinite(t)):
        raise InputError(f"references.t: expected at least 2 finite times, got shape {t.shape}")
    dt = float(setup.time_step)
    n = t.shape[0]
    steps = np.diff(t)
    if np.max(np.abs(steps - dt)) > 1e-9 * max(dt, 1.0) + 1e-12 * np.max(np.abs(t)):
        raise InputError(f"references.t: expected a uniform grid with step {dt} s, got steps "
                         f"between {steps.min():.6g} and {steps.max():.6g} s")
    r = np.zeros((n, REF_NPARAM))  # one REF row per sample
    for key, name, dim in (("x_ref", "x", 3), ("xd_ref", "xd", 3), ("theta_ref", "theta", 2),
                           ("thetad_ref", "thetad", 2), ("thetadd_ref", "thetadd", 2),
                           ("hand_position", "hand_position", 3),
                           ("hand_velocity", "hand_velocity", 3)):
        r[:, REF.slice(key)] = _series(name, getattr(refs, name), n, dim)
    ctrl_cfg = setup.controller
    free, con = ctrl_cfg.gain_sets()
    if refs.schedule is None and refs.constrained_schedule is None:
        gains = np.stack([free.flat(), con.flat()])[None, :, :]
    else:
        fs = (refs.schedule or GainSchedule()).flat(ctrl_cfg.free, n, ctrl_cfg.axes,
                                                    "schedule")
        cbase = ctrl_cfg.constrained if ctrl_cfg.constrained is not None else ctrl_cfg.free
        if refs.constrained_schedule is not None:
            cs = refs.constrained_schedule.flat(cbase, n, ctrl_cfg.axes,
                                                "constrained_schedule")
        elif ctrl_cfg.constrained is None:
            cs = fs
        else:
            cs = np.tile(con.flat(), (n, 1))
        gains = np.stack([fs, cs], axis=1)
    assert gains.shape[2] == GAIN_NPARAM
    if np.any(gains[:, :, GAIN.slice("B_theta")]
              > np.asarray(setup.robot.rotor_inertia) * (1.0 + 1e-12)):
        raise InputError("inertia_scaling: expected 0 < B_theta <= B (4.9) at every sample")
    robot = setup.robot
    q0 = _vec2("q", initial.q)
    theta0 = static_motor_position(robot, q0) if initial.theta is None else _vec2(
        "theta", initial.theta)
    if initial.phase not in (0, 1):
        raise InputError(f"initial phase: expected 0 or 1, got {initial.phase!r}")
    y0 = np.concatenate([q0, _vec2("qd", initial.qd), theta0, _vec2("thetad", initial.thetad),
                         [float(initial.phase), 0.0]])
    return {
        "arm": int(robot.arm_id),
        "prm": np.ascontiguousarray(robot.kernel_params(), dtype=np.float64),
        "plant": setup.plant.kernel_params(robot, setup.hand),
        "env": setup.environment.kernel_params(),
        "ctrl": ctrl_cfg.kernel_params(dt, float(initial.phase)),
        "gains": np.ascontiguousarray(gains, dtype=np.float64),
        "refs": r,
        "y0": y0,
        "dt": dt,
        "n": n,
        "t0": float(t[0]),
        "q_ref": _series("q", refs.q, n, 2),
    }


def _metadata(setup: SimulationSetup) -> dict:
    c = setup.controller
    return {
        "robot": setup.robot.name,
        "time_step": setup.time_step,
        "controller": {"law": c.law, "gravity": c.gravity,
                       "gravity_iterations": c.gravity_iterations,
                       "gravity_solver": c.gravity_solver, "error_at": c.error_at,
                       "axes": list(c.axes), "timing": c.timing, "sample_time": c.sample_time,
                       "transition": c.transition is not None},
        "environment": ("none" if setup.environment.law is None
                        else type(setup.environment.law).__name__),
        "force_convention": "force = force applied by the end-effector to the environment",
    }


def unpack_output(out: np.ndarray, packed: dict, metadata: dict) -> SimResult:
    """SimResult from the kernel's output array and the packed inputs."""
    r = packed["refs"]
    t = out[:, 0] + packed["t0"]
    return SimResult(
        t=t, q=out[:, 1:3].copy(), qd=out[:, 3:5].copy(), theta=out[:, 5:7].copy(),
        thetad=out[:, 7:9].copy(), joint_torque=out[:, 9:11].copy(),
        motor_torque=out[:, 11:13].copy(), x=out[:, 13:16].copy(), xd=out[:, 16:19].copy(),
        force=out[:, 19:22].copy(), normal_force=out[:, 22].copy(),
        hand_force=out[:, 23:26].copy(), phase=out[:, 26].copy(), gain_blend=out[:, 27].copy(),
        x_ref=r[:, REF.slice("x_ref")].copy(), xd_ref=r[:, REF.slice("xd_ref")].copy(),
        theta_ref=r[:, REF.slice("theta_ref")].copy(),
        thetad_ref=r[:, REF.slice("thetad_ref")].copy(),
        thetadd_ref=r[:, REF.slice("thetadd_ref")].copy(),
        hand_position=r[:, REF.slice("hand_position")].copy(), q_ref=packed["q_ref"].copy(),
        metadata=metadata)


def simulate(setup: SimulationSetup, initial: InitialState, refs: ReferenceInputs,
             metadata: dict | None = None) -> SimResult:
    """Simulate the closed loop with the compiled fixed-step Dormand-Prince kernel.

    Parameters
    ----------
    setup : SimulationSetup
    initial : InitialState
    refs : ReferenceInputs
        Defines the time grid (``refs.t``) and the reference signals.
    metadata : dict, optional
        Extra JSON-able entries for ``SimResult.metadata``.

    Returns
    -------
    SimResult
    """
    return simulate_packed(setup, pack_inputs(setup, initial, refs), metadata)


def simulate_packed(setup: SimulationSetup, packed: dict, metadata: dict | None = None
                    ) -> SimResult:
    """:func:`simulate` on inputs already packed by :func:`pack_inputs`.

    A sweep over surfaces packs the references and gains once and replaces
    ``packed["env"]`` (``Environment.kernel_params``) and ``setup`` per surface;
    ``packed`` is only read.

    Parameters
    ----------
    setup : SimulationSetup
        The setup ``packed`` describes (its environment names the result's).
    packed : dict
        :func:`pack_inputs`' output.
    metadata : dict, optional
        Extra JSON-able entries for ``SimResult.metadata``.

    Returns
    -------
    SimResult
    """
    from impedance_pbd.simulation._kernel import simulate_kernel

    p = packed
    out = simulate_kernel(p["arm"], p["prm"], p["plant"], p["env"], p["ctrl"], p["gains"],
                          p["refs"], p["y0"], p["dt"], p["n"])
    meta = _metadata(setup)
    meta.update(metadata or {})
    if not np.all(np.isfinite(out)):
        k = int(np.nonzero(~np.all(np.isfinite(out), axis=1))[0][0])
        raise InputError(f"simulation diverged (non-finite state) at t = {out[k, 0]:.4f} s; "
                         "check gains, time step and references")
    return unpack_output(out, p, meta)
