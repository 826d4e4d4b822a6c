"""The 3-D task on an n-joint arm from a URDF: ``impedance-pbd demo --scenario wipe-panda``.

The pipeline of the 2-D tasks (thesis ch. 6, appendix F.3; docs/theory.md §5)
on a 7-joint Franka Panda (or any serial arm given by ``--urdf``/``[arm]``):

1. demonstration: the arm in zero-gravity mode (gravity compensated at
   ``q_bar(theta)``, no translational stiffness), its tool orientation held by
   a rotational spring (the hand's grip), guided by a virtual hand (a
   spring-damper at the TCP) over a table: approach, press, wipe back and
   forth along x, a circle, lift off; simulated by the compiled n-joint
   kernel (:mod:`impedance_pbd.simulation._nlink_kernel`);
2. sensor chain as the 2-D tasks: link-side encoders (the Panda measures q on
   the link side), the F/T sensor in its own frame with the tool's weight,
   noise and bias, the weight removed as in appendix D.1;
3. identification on x, y and z (:func:`impedance_pbd.perception.identify`);
4. design in 3-D: ``K_x = k_f n n^T + k_p (I - n n^T)`` (F.3), the (F.4)
   setpoint ``x_demo + n n^T f_demo / k_f`` faded in and out, the demonstrated
   orientation held (6-D law with null-space damping);
5. replay on the nominal, a lowered, a stiffer, a softer and a tilted table;
   evaluation (force, tangential and orientation error, contact losses, the
   (6.7)-(6.8) force drop), torque- and joint-limit warnings; summary.json
   and report.html.

Task files: ``[task] robot = "panda"`` (or ``"urdf"`` with an ``[arm]`` table:
``[arm.robot]`` and ``[arm.joints]`` as a robot configuration, see
``robots/arms/panda.toml``) select this pipeline; see :class:`ArmTaskScenario`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd.config._validate import parse_table, spec
from impedance_pbd.errors import InputError

__all__ = ["ArmTaskScenario", "parse_arm_task", "is_arm_task", "run_arm_task",
           "ArmTaskResult", "write_arm_outputs", "arm_from_urdf", "run_arm_demo"]

ROBOTS = ("panda", "urdf")


#: Rotational stiffness and damping holding the tool's orientation, and the null-space
#: damping, of both the virtual hand ([hand]) and the replay ([design]) of the 3-D task.
ORIENTATION_STIFFNESS = 150.0  # N m/rad
ORIENTATION_DAMPING = 8.0  # N m s/rad
NULLSPACE_DAMPING = 0.5  # N m s/rad

@dataclass(frozen=True)
class ArmTaskInfo:
    """``[task]`` of a 3-D arm task."""

    name: str = field(metadata=spec("str"))
    description: str = field(default="", metadata=spec("str"))
    robot: str = field(default="panda", metadata=spec("str", choices=ROBOTS))
    time_step: float = field(default=D.SAMPLE_TIME, metadata=spec("float", minimum=0.0,
                                                         exclusive_minimum=True, unit="s"))


@dataclass(frozen=True)
class ArmEnvironmentSpec:
    """``[environment]``: the table, a horizontal Kelvin-Voigt plane below the home TCP."""

    stiffness: float = field(default=3000.0, metadata=spec("float", minimum=0.0,
                                                           exclusive_minimum=True,
                                                           unit="N/m"))
    damping: float = field(default=20.0, metadata=spec("float", minimum=0.0, unit="N s/m"))
    depth: float = field(default=0.06, metadata=spec("float", minimum=0.0,
                                                     exclusive_minimum=True, unit="m",
                                                     doc="table below the home TCP"))


@dataclass(frozen=True)
class ArmDemoSpec:
    """``[demonstration]``: the virtual hand and the held orientation."""

    press_force: float = field(default=10.0, metadata=spec("float", minimum=0.0,
                                                           exclusive_minimum=True, unit="N"))
    hand_stiffness: float = field(default=300.0, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="N/m"))
    hand_damping: float = field(default=25.0, metadata=spec("float", minimum=0.0,
                                                            unit="N s/m"))
    wipe_length: float = field(default=0.06, metadata=spec("float", minimum=0.0, unit="m"))
    circle_radius: float = field(default=0.04, metadata=spec("float", minimum=0.0, unit="m"))
    orientation_stiffness: float = field(default=ORIENTATION_STIFFNESS, metadata=spec(
        "float", minimum=0.0, unit="N m/rad"))
    orientation_damping: float = field(default=ORIENTATION_DAMPING, metadata=spec(
        "float", minimum=0.0, unit="N m s/rad"))
    nullspace_damping: float = field(default=NULLSPACE_DAMPING, metadata=spec(
        "float", minimum=0.0, unit="N m s/rad"))


@dataclass(frozen=True)
class ArmSensorSpec:
    """``[sensors]``: link-side encoders and the F/T sensor (appendix D.1)."""

    encoder: bool = field(default=True, metadata=spec("bool"))
    counts_per_rev: int = field(default=2 ** 19, metadata=spec("int", minimum=1))
    force_noise: float = field(default=D.FORCE_NOISE, metadata=spec("float", minimum=0.0, unit="N"))
    force_bias: tuple = field(default=(0.0, 0.0, 0.0), metadata=spec("vector", length=3,
                                                                      unit="N"))
    tool_weight: float = field(default=5.0, metadata=spec("float", minimum=0.0, unit="N"))
    seed: int = field(default=0, metadata=spec("int", minimum=0))


@dataclass(frozen=True)
class ArmDesignSpec:
    """``[design]``: (F.3) stiffness, damping and the held orientation of the replay."""

    k_f: float = field(default=D.K_F, metadata=spec("float", minimum=0.0,
                                                    exclusive_minimum=True, unit="N/m"))
    k_p: float = field(default=5000.0, metadata=spec("float", minimum=0.0,
                                                     exclusive_minimum=True, unit="N/m"))
    damping_ratio: float = field(default=0.8, metadata=spec("float", minimum=0.0))
    design_mass: float = field(default=0.0, metadata=spec(
        "float", minimum=0.0, unit="kg", doc="mass of D = 2 zeta sqrt(k m); 0: the arm's "
        "apparent Cartesian mass along each direction"))
    setpoint_ramp: float = field(default=0.2, metadata=spec("float", minimum=0.0, unit="s"))
    settle: float = field(default=0.5, metadata=spec("float", minimum=0.0, unit="s"))
    orientation_stiffness: float = field(default=ORIENTATION_STIFFNESS, metadata=spec(
        "float", minimum=0.0, unit="N m/rad"))
    orientation_damping: float = field(default=ORIENTATION_DAMPING, metadata=spec(
        "float", minimum=0.0, unit="N m s/rad"))
    nullspace_damping: float = field(default=NULLSPACE_DAMPING, metadata=spec(
        "float", minimum=0.0, unit="N m s/rad"))


@dataclass(frozen=True)
class ArmPerturbationSpec:
    """``[[perturbation]]``: offset (m, along the normal), stiffness_scale, tilt (deg about
    the table's y axis through the wipe's centre)."""

    name: str = field(metadata=spec("str"))
    offset: float = field(default=0.0, metadata=spec("float", unit="m"))
    stiffness_scale: float = field(default=1.0, metadata=spec("float", minimum=0.0,
                                                              exclusive_minimum=True))
    tilt: float = field(default=0.0, metadata=spec("float", minimum=-45.0, maximum=45.0,
                                                   unit="deg"))


@dataclass(frozen=True)
class ArmTaskScenario:
    """A validated 3-D arm task (see the module docstring)."""

    task: ArmTaskInfo = field(metadata=spec("table", sub=ArmTaskInfo))
    arm: dict | None = None  # the [arm] table (robot configuration), checked by build_arm
    environment: ArmEnvironmentSpec = field(default_factory=ArmEnvironmentSpec,
                                            metadata=spec("table", sub=ArmEnvironmentSpec))
    demonstration: ArmDemoSpec = field(default_factory=ArmDemoSpec,
                                       metadata=spec("table", sub=ArmDemoSpec))
    sensors: ArmSensorSpec = field(default_factory=ArmSensorSpec,
                                   metadata=spec("table", sub=ArmSensorSpec))
    design: ArmDesignSpec = field(default_factory=ArmDesignSpec,
                                  metadata=spec("table", sub=ArmDesignSpec))
    perturbation: tuple = field(default=(), metadata=spec("tables", sub=ArmPerturbationSpec))

    is_arm = True

    @property
    def name(self) -> str:
        """The task's name."""
        return self.task.name


def is_arm_task(data: dict) -> bool:
    """True when parsed task TOML selects this pipeline (``[task] robot`` panda or urdf)."""
    t = data.get("task")
    return isinstance(t, dict) and t.get("robot") in ROBOTS


def parse_arm_task(data: dict, where: str) -> ArmTaskScenario:
    """Validate a parsed 3-D task (``where`` names the file in errors)."""
    data = dict(data)
    arm = data.pop("arm", None)
    if arm is not None and not isinstance(arm, dict):
        raise InputError(f"{where}: [arm]: expected a table with [arm.robot] and [arm.joints]")
    task = parse_table(ArmTaskScenario, data, where)
    if task.task.robot == "urdf" and arm is None:
        raise InputError(f"{where}: [task] robot = \"urdf\" needs an [arm] table "
                         f"([arm.robot] urdf, ee_frame; [arm.joints] stiffness, rotor_inertia)")
    if arm is not None:
        object.__setattr__(task, "arm", arm)
    return task


def arm_from_urdf(urdf: str, ee_frame: str, base: dict | None = None) -> dict:
    """An ``[arm]`` table for a URDF and its end-effector frame.

    Joint data default to the shipped Panda's stated assumptions (K = 7000 N m/rad,
    B = 0.1 kg m^2, D = 1 N m s/rad; robots/arms/panda.toml) and the URDF's effort
    limits; ``base`` (an ``[arm]`` table) overrides them.
    """
    base = dict(base or {})
    robot = dict(base.get("robot", {}))
    robot.update({"urdf": str(urdf), "ee_frame": str(ee_frame)})
    joints = dict(base.get("joints", {}))
    joints.setdefault("stiffness", 7000.0)
    joints.setdefault("rotor_inertia", 0.1)
    joints.setdefault("damping", 1.0)
    return {"robot": robot, "joints": joints}


def build_arm(task: ArmTaskScenario, where: str | None = None):
    """The task's :class:`UrdfArm` with flexible joints and a home pose."""
    from impedance_pbd.robots import panda
    from impedance_pbd.robots._flexible import FlexibleJoints, load_arm_config
    from impedance_pbd.robots._urdf import UrdfArm

    if task.task.robot == "panda" and task.arm is None:
        return panda()
    where = where or f"{task.name}: [arm]"
    tables = task.arm or {}
    doc = {"robot": dict(tables.get("robot", {})), "joints": dict(tables.get("joints", {}))}
    extra = set(tables) - {"robot", "joints"}
    if extra:
        raise InputError(f"{where}: unknown table(s) {sorted(extra)}; expected robot, joints")
    scalar = {k: v for k, v in doc["joints"].items() if not isinstance(v, list)}
    # one number per joint: sized once the URDF's joint count is known
    probe = UrdfArm(_resolve(doc["robot"]), doc["robot"].get("ee_frame", ""),
                    locked_joints=doc["robot"].get("locked_joints", ()))
    for k, v in scalar.items():
        doc["joints"][k] = [float(v)] * probe.dof
    doc["joints"].setdefault("torque_limit", [float(e) if np.isfinite(e) and e > 0 else 1e9
                                              for e in probe.limits.effort])
    try:
        arm = load_arm_config(doc).build()
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    if arm.home is None:  # the middle of the joint ranges (0 where a range is unbounded)
        lo, hi = arm.limits.lower, arm.limits.upper
        arm.home = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
    assert isinstance(arm.joints, FlexibleJoints)
    sv = np.linalg.svd(arm.geometric_jacobian(arm.home), compute_uv=False)
    if arm.dof < 6 or sv[-1] < 1e-2 * sv[0]:
        raise InputError(f"{where}: the home pose {np.round(arm.home, 4).tolist()} rad is "
                         f"singular for a 6-D task (Jacobian singular values "
                         f"{np.round(sv, 4).tolist()}); give [arm.robot] home")
    return arm


def _resolve(robot: dict) -> str:
    import os

    from impedance_pbd.robots._flexible import resolve_urdf

    if not isinstance(robot.get("urdf"), str):
        raise InputError("[arm.robot] urdf: expected a string")
    return resolve_urdf(robot["urdf"], os.getcwd())


# ----------------------------------------------------------------------------------------
# demonstration
# ----------------------------------------------------------------------------------------
def _min_jerk(p0, p1, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    w = 10 * s**3 - 15 * s**4 + 6 * s**5
    return np.asarray(p0, dtype=float) + w * (np.asarray(p1, dtype=float) - np.asarray(p0))


def hand_path(task: ArmTaskScenario, x0: np.ndarray, z_table: float) -> np.ndarray:
    """The virtual hand's path (n, 3), m, at ``time_step``: approach, press, wipe, circle,
    lift off (durations in seconds at 1 ms: 1, 1, 0.5, 3 x 1, 0.5 + 2.5 + 0.5, 0.3, 1.2)."""
    d = task.demonstration
    dt = task.task.time_step

    def n(sec: float) -> int:
        return max(2, int(round(sec / dt)))

    depth = d.press_force / task.environment.stiffness + d.press_force / d.hand_stiffness
    above = np.array([x0[0], x0[1], z_table + 0.03])
    press = np.array([x0[0], x0[1], z_table - depth])
    parts = [_min_jerk(x0, above, n(1.0)), _min_jerk(above, press, n(1.0)),
             np.tile(press, (n(0.5), 1))]
    L = d.wipe_length
    for dx in (L, -2 * L, L):  # back and forth along x
        parts.append(_min_jerk(parts[-1][-1], parts[-1][-1] + [dx, 0, 0], n(1.0)))
    c = parts[-1][-1]
    r = d.circle_radius
    ang = _min_jerk([0.0], [2 * np.pi], n(2.5))[:, 0]
    parts.append(_min_jerk(c, c + [r, 0, 0], n(0.5)))
    parts.append(c + r * np.column_stack([np.cos(ang), np.sin(ang), 0 * ang]))
    parts.append(_min_jerk(parts[-1][-1], c, n(0.5)))
    parts.append(np.tile(c, (n(0.3), 1)))
    parts.append(_min_jerk(c, [c[0], c[1], z_table + 0.05], n(1.2)))
    return np.vstack(parts)


@dataclass
class ArmTaskResult:
    """Everything a 3-D task run produced (see :func:`run_arm_task`)."""

    task: ArmTaskScenario
    arm: Any
    demo: Any
    log: Any
    identification: Any
    plan: dict
    replays: dict
    summary: dict
    timings: dict


def _surface(task, x_center, z_table, p: ArmPerturbationSpec | None):
    from impedance_pbd.contact import Environment, KelvinVoigt, Plane

    e = task.environment
    point = np.array([x_center[0], x_center[1], z_table])
    normal = np.array([0.0, 0.0, 1.0])
    k = e.stiffness
    if p is not None:
        a = np.radians(p.tilt)
        normal = np.array([-np.sin(a), 0.0, np.cos(a)])  # about the table's y axis
        point = point + p.offset * normal
        k = k * p.stiffness_scale
    return Environment(Plane(point=point, normal=normal), KelvinVoigt(k, e.damping))


def _demonstrate(task, arm, table, xh):
    from impedance_pbd.control import CartesianGainsN
    from impedance_pbd.logs import DemonstrationLog
    from impedance_pbd.signals import EncoderModel, ForceSensorModel, remove_tool_weight
    from impedance_pbd.simulation import HandGuide, NLinkReferences, NLinkSetup, simulate_nlink

    d, s = task.demonstration, task.sensors
    dt = task.task.time_step
    x0, R0 = arm.end_effector_pose(arm.home)
    grip = CartesianGainsN(stiffness=0.0, damping=0.0,
                           rotational_stiffness=d.orientation_stiffness,
                           rotational_damping=d.orientation_damping,
                           nullspace_damping=d.nullspace_damping)
    setup = NLinkSetup(arm, grip, table, dt=dt, control_period=dt,
                       hand=HandGuide(d.hand_stiffness * np.eye(3), d.hand_damping * np.eye(3)))
    refs = NLinkReferences(x=np.tile(x0, (xh.shape[0], 1)), rotation=R0, hand_position=xh,
                           hand_velocity=np.gradient(xh, dt, axis=0))
    sim = simulate_nlink(setup, refs)
    if not np.any(sim.f_n > 0.0):
        raise InputError(f"{task.name}: the demonstration never touches the table")
    q = sim.q
    if s.encoder:  # link-side encoders (the Panda measures q on the link side)
        q = EncoderModel(counts_per_rev=s.counts_per_rev).measure(q)
    pose = [arm.end_effector_pose(qi) for qi in q]
    position = np.array([p[0] for p in pose])
    R = np.array([p[1] for p in pose])  # sensor frame from the encoders
    R_true = sim.rotation
    g = np.asarray(arm.gravity_vector, dtype=float)
    g_dir = g / np.linalg.norm(g)
    on_tool = -sim.f_env + s.tool_weight * g_dir  # reaction on the tool plus its weight
    sensor = ForceSensorModel(noise_std=s.force_noise, bias=tuple(s.force_bias),
                              seed=s.seed).measure(np.einsum("nji,nj->ni", R_true, on_tool))
    force = -remove_tool_weight(sensor, R, s.tool_weight, tuple(g_dir))  # appendix D.1
    log = DemonstrationLog(t=sim.t.copy(), position=position, force=force,
                           source=f"{task.name} (simulated demonstration, {arm.name})")
    return sim, log, R0


def apparent_masses(arm, q, normal) -> tuple[float, float]:
    """The arm's apparent Cartesian mass at ``q`` (n,), kg, along ``normal`` (3,) and the
    mean of the two directions across it: ``Lambda = (J (M + B)^{-1} J^T)^{-1}`` with the
    rotor inertias B added to the link inertia (rigid joints, translation only)."""
    J = arm.jacobian(q)
    Lam = np.linalg.inv(J @ np.linalg.solve(arm.mass_matrix(q) + np.diag(arm.rotor_inertia),
                                            J.T))
    n = np.asarray(normal, dtype=float)
    P = np.eye(3) - np.outer(n, n)
    return float(n @ Lam @ n), float(0.5 * np.trace(P @ Lam @ P))


def _limit_warnings(arm, q: np.ndarray, where: str) -> list[str]:
    lim = arm.limits
    out = []
    for i in range(arm.dof):
        lo, hi = lim.lower[i], lim.upper[i]
        if np.any(q[:, i] < lo) or np.any(q[:, i] > hi):
            out.append(f"{where}: joint {arm.joint_names[i]} leaves its limits "
                       f"[{lo:.4g}, {hi:.4g}] rad (range {q[:, i].min():.4g} to "
                       f"{q[:, i].max():.4g} rad)")
    return out


def _torque_warnings(arm, tau_m: np.ndarray, where: str) -> list[str]:
    lim = arm.joints.torque_limit
    out = []
    peak = np.abs(tau_m).max(axis=0)
    for i in np.flatnonzero(peak >= lim * (1.0 - 1e-9)):
        frac = float(np.mean(np.abs(tau_m[:, i]) >= lim[i] * (1.0 - 1e-9)))
        out.append(f"{where}: joint {arm.joint_names[i]} motor torque at its limit "
                   f"{lim[i]:.4g} N m for {100 * frac:.2g} % of the run; the plan exceeds "
                   f"the arm's torque limits")
    return out


def _identified_surface(task: ArmTaskScenario, log: Any, table: Any):
    """Identify the demonstration on xyz; its longest contact segment and its errors.

    Returns ``(identification, segment, normal, normal_error_deg, surface_error_m)``:
    the unit normal oriented like the table's, its angle to the table's normal and
    the distance of the identified surface point from the table's plane.
    """
    from impedance_pbd.perception import EstimatorParams, identify, parse_axes

    d = task.design
    ident = identify(log, EstimatorParams(axes=parse_axes("xyz")), k_f=d.k_f, k_p=d.k_p)
    segs = [s for s in ident.segments if s.in_contact and s.normal is not None]
    if not segs:
        raise InputError(f"{task.name}: no contact segment with a normal was identified")
    seg = max(segs, key=lambda s: s.end_index - s.start_index)
    normal = np.asarray(seg.normal, dtype=float)
    normal = normal / np.linalg.norm(normal)
    if normal @ table.plane.normal < 0:
        normal = -normal
    normal_err = float(np.degrees(np.arccos(min(1.0, abs(normal @ table.plane.normal)))))
    surf_err = abs(float((np.asarray(seg.surface_point) - table.plane.point)
                         @ table.plane.normal))
    return ident, seg, normal, normal_err, surf_err


def _static_torque_warnings(arm: Any, q: np.ndarray, force: np.ndarray, dt: float) -> list[str]:
    """The plan's static check: ``|g(q) + J^T f|`` at the demonstrated configurations
    (every 10 ms) against each joint's torque limit, one warning per joint over it."""
    step = max(1, int(round(0.01 / dt)))
    need = np.array([np.abs(arm.gravity(qk) + arm.jacobian(qk).T @ f)
                     for qk, f in zip(q[::step], force[::step], strict=True)])
    return [f"plan: joint {arm.joint_names[i]} needs {need[:, i].max():.4g} N m statically, "
            f"above its limit {arm.joints.torque_limit[i]:.4g} N m"
            for i in np.flatnonzero(need.max(axis=0) > arm.joints.torque_limit)]


def _acceptance(task: ArmTaskScenario, replays: dict[str, dict[str, Any]], f_demo: float,
                surf_err: float, normal_err: float) -> dict[str, Any]:
    """Issue 11's acceptance figures of the 3-D task from its replays' evaluations.

    Surface (m) and normal (deg) errors of the identification; the nominal mean
    normal force against the demonstrated ``f_demo`` (N); the lowered surface's
    force drop against (6.8), ``k_E k_f / (k_E + k_f)`` times the offset; the
    largest tangential (mm) and orientation (deg) errors; contact losses.
    """
    from impedance_pbd.control import apparent_stiffness

    d = task.design
    nominal = replays["nominal"]
    acceptance: dict[str, Any] = {
        "surface_error_mm": 1e3 * surf_err, "surface_within_1mm": surf_err < 1e-3,
        "normal_error_deg": normal_err, "normal_within_1deg": normal_err < 1.0,
        "nominal_force_error_percent": 100 * (nominal["mean_normal_force_N"] - f_demo) / f_demo,
        "tangential_error_max_mm": max(v["tangential_error_max_mm"] for v in replays.values()),
        "orientation_error_max_deg": max(v["orientation_error_max_deg"]
                                         for v in replays.values()),
        "contact_losses": sum(v["contact_losses"] for v in replays.values()),
    }
    acceptance["nominal_force_within_10_percent"] = abs(
        acceptance["nominal_force_error_percent"]) < 10.0
    lowered = [p for p in task.perturbation if p.offset < 0 and p.tilt == 0
               and p.stiffness_scale == 1]
    if lowered:
        p = lowered[0]
        drop = nominal["mean_normal_force_N"] - replays[p.name]["mean_normal_force_N"]
        pred = float(apparent_stiffness(task.environment.stiffness, d.k_f) * -p.offset)
        acceptance.update({"lowered_surface": p.name, "force_drop_N": drop,
                           "force_drop_predicted_N": pred,
                           "force_drop_error_percent": 100 * (drop - pred) / pred,
                           "force_drop_within_15_percent": abs(drop - pred) < 0.15 * pred})
    acceptance["tangential_error_below_5mm"] = acceptance["tangential_error_max_mm"] < 5.0
    acceptance["orientation_error_below_2deg"] = acceptance["orientation_error_max_deg"] < 2.0
    return acceptance


def run_arm_task(task: ArmTaskScenario, progress=None) -> ArmTaskResult:
    """Run the 3-D task: demonstrate, identify on xyz, design, replay, evaluate.

    Parameters
    ----------
    task : ArmTaskScenario
    progress : callable, optional
        Called with one line per stage.

    Returns
    -------
    ArmTaskResult
        ``summary`` holds the figures of summary.json (SI units; mm and deg where
        the key says so).
    """
    from impedance_pbd.control import CartesianGainsN, quaternion_error
    from impedance_pbd.perception._design import replay_setpoint, stiffness_design
    from impedance_pbd.simulation import NLinkReferences, NLinkSetup, simulate_nlink

    say = progress or (lambda _msg: None)
    timings = {}
    t0 = time.perf_counter()
    arm = build_arm(task)
    dt = task.task.time_step
    x0, R0 = arm.end_effector_pose(arm.home)
    z_table = float(x0[2] - task.environment.depth)
    table = _surface(task, x0, z_table, None)
    xh = hand_path(task, x0, z_table)
    say(f"demonstration: {arm.name} ({arm.dof} joints), {xh.shape[0] * dt:.1f} s")
    sim, log, R_ref = _demonstrate(task, arm, table, xh)
    timings["demonstration"] = time.perf_counter() - t0
    warnings = _limit_warnings(arm, sim.q, "demonstration")

    t1 = time.perf_counter()
    say("identification on x, y, z")
    d = task.design
    ident, seg, normal, normal_err, surf_err = _identified_surface(task, log, table)
    timings["identification"] = time.perf_counter() - t1

    # design (F.3)-(F.4): offset faded in and out at the segment's ends
    t = log.t
    Kx = stiffness_design(normal, d.k_f, d.k_p)
    P = np.outer(normal, normal)
    if d.design_mass > 0:
        m_n = m_t = d.design_mass
    else:  # apparent mass (J (M + B)^{-1} J^T)^{-1} at the contact's middle, rigid joints
        m_n, m_t = apparent_masses(arm, sim.q[(seg.start_index + seg.end_index) // 2], normal)
    Dx = 2 * d.damping_ratio * (np.sqrt(d.k_f * m_n) * P
                                + np.sqrt(d.k_p * m_t) * (np.eye(3) - P))
    ramp = max(d.setpoint_ramp, dt)
    w = np.clip(np.minimum(t - seg.start_time, seg.end_time - t) / ramp, 0.0, 1.0)
    x_demo = log.position
    x_ref = replay_setpoint(x_demo, log.force, normal, d.k_f, weight=w)  # (F.4)
    xd_ref = np.gradient(x_demo, dt, axis=0)
    gains = CartesianGainsN(stiffness=Kx, damping=Dx,
                            rotational_stiffness=np.asarray(d.orientation_stiffness),
                            rotational_damping=np.asarray(d.orientation_damping),
                            nullspace_damping=d.nullspace_damping)
    refs = NLinkReferences(x=x_ref, xd=xd_ref, rotation=R_ref)
    plan = {"t": t, "x_ref": x_ref, "xd_ref": xd_ref, "stiffness": Kx, "damping": Dx,
            "rotation": R_ref, "normal": normal, "window": (seg.start_time + d.settle,
                                                            seg.end_time - d.settle)}
    warnings += _static_torque_warnings(arm, sim.q, log.force, dt)

    a0, a1 = plan["window"]
    win = (t >= a0) & (t <= a1)
    if not np.any(win):
        raise InputError(f"{task.name}: the contact is shorter than twice the settle time "
                         f"({d.settle} s)")
    f_demo = float(sim.f_n[win].mean())
    surfaces = [("nominal", None)] + [(p.name, p) for p in task.perturbation]
    replays: dict[str, dict[str, Any]] = {}
    results = {}
    for name, p in surfaces:
        t2 = time.perf_counter()
        say(f"replay on the {name} table")
        env = _surface(task, x0, z_table, p)
        r = simulate_nlink(NLinkSetup(arm, gains, env, dt=dt, control_period=dt), refs)
        results[name] = r
        tang = (r.x - sim.x) @ (np.eye(3) - P)
        ori = [np.degrees(2 * np.arcsin(min(1.0, float(np.linalg.norm(
                   quaternion_error(R, R_ref)[1])))))
               for R in r.rotation[win]]
        on = r.f_n[win] > 0
        losses = int(np.sum(np.diff(on.astype(int)) < 0)) + int(not on[0])
        ev = {"mean_normal_force_N": float(r.f_n[win].mean()),
              "demonstrated_mean_normal_force_N": f_demo,
              "tangential_error_max_mm": 1e3 * float(np.linalg.norm(tang[win], axis=1).max()),
              "orientation_error_max_deg": float(max(ori)),
              "contact_losses": losses,
              "peak_torque_fraction": float(np.max(np.abs(r.tau_m)
                                                   / arm.joints.torque_limit)),
              "surface": {"offset_m": 0.0 if p is None else p.offset,
                          "stiffness_N_per_m": env.law.stiffness,
                          "tilt_deg": 0.0 if p is None else p.tilt}}
        replays[name] = ev
        warnings += _torque_warnings(arm, r.tau_m, f"replay {name}")
        warnings += _limit_warnings(arm, r.q, f"replay {name}")
        if losses:
            warnings.append(f"replay {name}: contact lost {losses} time(s)")
        timings[f"replay {name}"] = time.perf_counter() - t2

    acceptance = _acceptance(task, replays, f_demo, surf_err, normal_err)
    summary = {
        "task": task.name, "robot": arm.name, "joints": arm.dof, "ee_frame": arm.ee_frame,
        "identification": {"normal": normal.tolist(),
                           "surface_point": np.asarray(seg.surface_point).tolist(),
                           "contact": [float(seg.start_time), float(seg.end_time)]},
        "plan": {"k_f": d.k_f, "k_p": d.k_p, "damping": Dx.tolist(),
                 "orientation_stiffness": d.orientation_stiffness,
                 "orientation_damping": d.orientation_damping,
                 "nullspace_damping": d.nullspace_damping, "window_s": [a0, a1],
                 "design_mass_kg": [m_n, m_t]},
        "replays": replays, "acceptance": acceptance, "warnings": warnings,
    }
    timings["total"] = time.perf_counter() - t0
    return ArmTaskResult(task=task, arm=arm, demo=sim, log=log, identification=ident,
                         plan=plan, replays=results, summary=summary, timings=timings)


def write_arm_outputs(result: ArmTaskResult, stage, say=None) -> dict:
    """Write summary.json, report.html, demonstration.csv and plan.csv into ``stage``."""
    from pathlib import Path

    from impedance_pbd._io import atomic_write_text, write_json
    from impedance_pbd.logs import write_log
    from impedance_pbd.report._html import HtmlReport, new_figure

    say = say or (lambda _msg: None)
    stage = Path(stage)
    say("writing the log, the plan and summary.json")
    write_log(result.log, stage / "demonstration.csv")
    p = result.plan
    K, D = p["stiffness"].ravel(), p["damping"].ravel()
    rows = ["t,x_ref,y_ref,z_ref,xd_ref,yd_ref,zd_ref," + ",".join(
        f"K{i}{j}" for i in range(3) for j in range(3)) + "," + ",".join(
        f"D{i}{j}" for i in range(3) for j in range(3))]
    for k in range(p["t"].size):
        vals = [p["t"][k], *p["x_ref"][k], *p["xd_ref"][k], *K, *D]
        rows.append(",".join(repr(float(v)) for v in vals))
    atomic_write_text(stage / "plan.csv", "\n".join(rows) + "\n")
    s = result.summary
    write_json(stage / "summary.json", s)
    say("writing figures and report.html")
    rep = HtmlReport(f"{s['task']}: {s['robot']} ({s['joints']} joints)")
    rep.section("Task").paragraph(
        "Demonstration in zero-gravity mode guided by a virtual hand, identification on x, y "
        "and z, the 3-D plan K_x = k_f n n^T + k_p (I - n n^T) (F.3) with the (F.4) setpoint "
        "and the demonstrated orientation held, replayed with the 6-D Cartesian impedance "
        "law (1 kHz sampled, null-space damping) on the nominal and perturbed tables. "
        "Figures of the window " + f"{s['plan']['window_s'][0]:.2f}-"
        f"{s['plan']['window_s'][1]:.2f} s (the contact without its settling ends).")
    rep.section("Acceptance").table([[k, v] for k, v in s["acceptance"].items()],
                                    header=["figure", "value"])
    rep.section("Replays").table(
        [[n, v["mean_normal_force_N"], v["tangential_error_max_mm"],
          v["orientation_error_max_deg"], v["contact_losses"], v["peak_torque_fraction"]]
         for n, v in s["replays"].items()],
        header=["surface", "mean normal force (N)", "tangential error max (mm)",
                "orientation error max (deg)", "contact losses", "peak |tau_m| / limit"])
    fig = new_figure((8.0, 3.2))
    ax = fig.add_subplot()
    t = result.demo.t
    ax.plot(t, result.demo.f_n, "k", lw=1.2, label="demonstration")
    for name, r in result.replays.items():
        ax.plot(t, r.f_n, lw=0.8, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("normal force (N)")
    ax.legend(fontsize=7)
    rep.section("Normal force").figure(fig, "normal contact force, demonstration and replays",
                                       name="force.png")
    fig = new_figure((5.0, 4.0))
    ax = fig.add_subplot()
    ax.plot(result.demo.x[:, 0], result.demo.x[:, 1], "k", lw=1.2, label="demonstration")
    r = result.replays["nominal"]
    ax.plot(r.x[:, 0], r.x[:, 1], lw=0.8, label="replay, nominal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    rep.section("Wipe in the table's plane").figure(fig, "TCP path seen from above",
                                                    name="path.png")
    if s["warnings"]:
        rep.section("Warnings")
        for w in s["warnings"]:
            rep.paragraph(w)
    atomic_write_text(stage / "report.html", rep.render())
    return s


def run_arm_demo(args, task, start: float) -> int:
    """``impedance-pbd demo`` for a 3-D task (``--urdf FILE --ee-frame NAME`` optional)."""
    import dataclasses
    import logging
    from pathlib import Path

    from impedance_pbd._io import staged_dir
    from impedance_pbd.cli._output import Stages, compile_notice

    if bool(args.urdf) != bool(args.ee_frame):
        raise InputError("--urdf and --ee-frame: expected both (the URDF and its "
                         "end-effector frame)")
    if not getattr(task, "is_arm", False):
        raise InputError(f"--urdf: task {task.name!r} is a 2-D task on the thesis's arms; "
                         f"--urdf applies to 3-D tasks (e.g. --scenario wipe-panda)")
    if args.urdf:
        import os

        if not os.path.isfile(args.urdf):
            raise InputError(f"--urdf: no such file {args.urdf!r}")
        info = dataclasses.replace(task.task, robot="urdf")
        task = dataclasses.replace(task, task=info,
                                   arm=arm_from_urdf(os.path.abspath(args.urdf), args.ee_frame,
                                                     task.arm))
    n_stages = 2 + 1 + len(task.perturbation) + 3
    log = logging.getLogger("impedance_pbd.cli")
    with Stages(n_stages, quiet=args.quiet) as say:
        say.start = start
        say(f"task {task.name}: {task.task.description}")
        compile_notice(modules=("impedance_pbd.perception._kernel",
                                "impedance_pbd.simulation._nlink_kernel",
                                "impedance_pbd.robots._chain"))
        out = Path(args.out)
        extra = [args.scenario, args.urdf]
        with staged_dir(out, extra) as stage:
            result = run_arm_task(task, progress=say)
            summary = write_arm_outputs(result, stage, say)
        say("done")
    for name, ev in summary["replays"].items():
        log.info("  %9s: mean normal force %.3g N (demonstrated %.3g N); tangential error "
                 "max %.3g mm; orientation error max %.3g deg; contact losses %d", name,
                 ev["mean_normal_force_N"], ev["demonstrated_mean_normal_force_N"],
                 ev["tangential_error_max_mm"], ev["orientation_error_max_deg"],
                 ev["contact_losses"])
    for w in summary["warnings"]:
        log.warning("%s", w)
    log.info("report: %s", out / "report.html")
    return 0
