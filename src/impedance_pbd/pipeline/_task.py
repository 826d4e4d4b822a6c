"""Task scenarios of the demonstration pipeline (``impedance-pbd demo``).

A task file is TOML with these tables (every key optional unless marked;
unknown keys, wrong types and non-physical values are one-line errors naming
the file, table and key):

``[task]``            name (required), description, robot ("laboratory" |
                      "simulation"), gravity (3-vector, m/s^2; default the
                      robot's), axes (the two controlled/identified axes),
                      time_step (s)
``[environment]``     the demonstrated surface, as in simulation scenarios:
                      model, stiffness (N/m), damping (N s/m), exponent,
                      point (m), normal (outward), friction, friction_velocity
``[plant]``           joint damping, motor friction, torque limits (as in
                      simulation scenarios)
``[demonstration]``   the virtual hand: start (3-vector, m), hold (s),
                      hand_stiffness (N/m), hand_damping (N s/m),
                      speed_variation, tremor (m), seed, gravity ("plain"
                      g(theta), as in the thesis's zero-gravity mode, or "motor")
``[[demonstration.waypoint]]``  position (3-vector, m: only the controlled
                      axes matter, the third follows from the kinematics),
                      duration (s) of the move to it
``[sensors]``         encoder (bool), counts_per_rev, force_noise (N),
                      force_bias (3-vector, N), seed, velocity_window (samples of
                      the (6.2) motor-velocity estimate logged as thetad1/2),
                      tool_weight (N, the F/T sensor carries it and the
                      appendix-D.1 chain removes it; 0 = no tool)
``[identification]``  detector ("threshold" | "model"), force_threshold (N),
                      kv, bv, xh, th, a, u, prefilter_hz (4th-order
                      Butterworth before identification, 0 = off)
``[design]``          k_f, k_p (N/m), position_filter_hz (2nd order, 20),
                      force_filter_hz (1st order, 5), downsample (10),
                      setpoint_ramp, setpoint_ramp_out (s; fade-in/out of
                      the (F.4) offset, 0 = the thesis's literal design),
                      merge_gap (s; impact bounces closer than this are one
                      contact), min_contact (s; shorter touches stay free)
``[replay]``          free gains table (stiffness, damping per controlled
                      axis, inertia_scaling), damping_normal, damping_tangent
                      (N s/m) and inertia_scaling of constrained motion,
                      transition (force_high, force_low, omega_n, zeta),
                      timing ("sampled" | "continuous"), settle (s, excluded
                      from steady-state figures), tail (s simulated after
                      the plan ends)
``[[perturbation]]``  name, offset (m, the surface moved along its outward
                      normal; -0.02 lowers it by 2 cm), stiffness_scale,
                      tilt (deg, about the axis normal to the controlled
                      plane), friction (coefficient, or -1 to keep)
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from impedance_pbd import defaults as D
from impedance_pbd.config._validate import check_run_size, parse_table, spec
from impedance_pbd.errors import InputError
from impedance_pbd.scenarios._schema import (
    SIM_BYTES_PER_STEP,
    SIM_SECONDS_PER_STEP,
    EnvironmentSpec,
    GainSpec,
    PlantSpec,
    TransitionSpec,
)

__all__ = ["TaskScenario", "load_task", "parse_task", "builtin_tasks", "builtin_task_text",
           "check_reach"]

_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class TaskInfo:
    """``[task]``."""

    name: str = field(metadata=spec("str"))
    description: str = field(default="", metadata=spec("str"))
    robot: str = field(default="laboratory",
                       metadata=spec("str", choices=("simulation", "laboratory")))
    gravity: tuple | None = field(default=None, metadata=spec("vector", length=3,
                                                              unit="m/s^2"))
    axes: tuple = field(default=("x", "z"), metadata=spec("strings", choices=_AXES))
    time_step: float = field(default=1e-3, metadata=spec("float", minimum=0.0,
                                                         exclusive_minimum=True, unit="s"))

    def __post_init__(self) -> None:
        if len(self.axes) != 2 or len(set(self.axes)) != 2:
            raise InputError(f"axes: expected 2 distinct axes (the arm has 2 DOF), "
                             f"got {list(self.axes)}")


@dataclass(frozen=True)
class WaypointSpec:
    """``[[demonstration.waypoint]]``: where the hand moves next and how long it takes."""

    position: tuple = field(metadata=spec("vector", length=3, unit="m"))
    duration: float = field(metadata=spec("float", minimum=0.0, exclusive_minimum=True,
                                          unit="s"))


@dataclass(frozen=True)
class DemoSpec:
    """``[demonstration]``."""

    start: tuple = field(metadata=spec("vector", length=3, unit="m"))
    waypoint: tuple = field(metadata=spec("tables", sub=WaypointSpec))
    hold: float = field(default=0.5, metadata=spec("float", minimum=0.0, unit="s"))
    hand_stiffness: float = field(default=300.0, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="N/m"))
    hand_damping: float = field(default=20.0, metadata=spec("float", minimum=0.0,
                                                            unit="N s/m"))
    speed_variation: float = field(default=0.1, metadata=spec("float", minimum=0.0,
                                                              maximum=0.5))
    tremor: float = field(default=2e-4, metadata=spec("float", minimum=0.0, maximum=0.01,
                                                      unit="m"))
    seed: int = field(default=1, metadata=spec("int", minimum=0))
    gravity: str = field(default="plain", metadata=spec("str", choices=("plain", "motor")))

    def __post_init__(self) -> None:
        if not self.waypoint:
            raise InputError("waypoint: expected at least one [[demonstration.waypoint]]")


@dataclass(frozen=True)
class SensorSpec:
    """``[sensors]``."""

    encoder: bool = field(default=True, metadata=spec("bool"))
    counts_per_rev: float = field(default=2000.0, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))
    force_noise: float = field(default=0.05, metadata=spec("float", minimum=0.0, unit="N"))
    force_bias: tuple = field(default=(0.0, 0.0, 0.0), metadata=spec("vector", length=3,
                                                                     unit="N"))
    seed: int = field(default=2, metadata=spec("int", minimum=0))
    velocity_window: int = field(default=10, metadata=spec("int", minimum=1))
    tool_weight: float = field(default=0.95, metadata=spec("float", minimum=0.0, unit="N"))


@dataclass(frozen=True)
class IdentSpec:
    """``[identification]`` (defaults: the thesis's experiments, docs/theory.md §6.3)."""

    detector: str = field(default="threshold", metadata=spec(
        "str", choices=("threshold", "model")))
    force_threshold: float = field(default=D.FORCE_THRESHOLD, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="N"))
    kv: float = field(default=D.K_V, metadata=spec("float", minimum=0.0,
                                                   exclusive_minimum=True, unit="N/m"))
    bv: float = field(default=D.B_V, metadata=spec("float", minimum=0.0,
                                                   exclusive_minimum=True, unit="N s/m"))
    xh: float = field(default=D.X_H, metadata=spec("float", minimum=0.0,
                                                   exclusive_minimum=True, unit="m"))
    th: float = field(default=D.T_H, metadata=spec("float", minimum=0.0,
                                                   exclusive_minimum=True, unit="s"))
    a: float = field(default=D.A_EXPERIMENT, metadata=spec("float", minimum=0.0,
                                                           exclusive_minimum=True))
    u: float = field(default=D.U, metadata=spec("float", minimum=0.0, exclusive_minimum=True))
    prefilter_hz: float = field(default=D.PREFILTER_HZ, metadata=spec("float", minimum=0.0,
                                                                      unit="Hz"))


@dataclass(frozen=True)
class DesignSpec:
    """``[design]`` (docs/theory.md §2.10, 5.4)."""

    k_f: float = field(default=D.K_F, metadata=spec("float", minimum=0.0,
                                                    exclusive_minimum=True, unit="N/m"))
    k_p: float = field(default=D.K_P, metadata=spec("float", minimum=0.0,
                                                    exclusive_minimum=True, unit="N/m"))
    position_filter_hz: float = field(default=D.POSITION_FILTER_HZ, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="Hz"))
    force_filter_hz: float = field(default=D.FORCE_FILTER_HZ, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="Hz"))
    # None: from the log's rate to PLAN_RATE_HZ (10 for a 1 kHz log)
    downsample: int | None = field(default=None, metadata=spec("int", minimum=1))
    setpoint_ramp: float = field(default=D.SETPOINT_RAMP, metadata=spec(
        "float", minimum=0.0, unit="s"))
    setpoint_ramp_out: float = field(default=D.SETPOINT_RAMP_OUT, metadata=spec(
        "float", minimum=0.0, unit="s"))
    merge_gap: float = field(default=D.MERGE_GAP, metadata=spec("float", minimum=0.0,
                                                                unit="s"))
    min_contact: float = field(default=D.MIN_CONTACT, metadata=spec("float", minimum=0.0,
                                                                    unit="s"))


@dataclass(frozen=True)
class ReplaySpec:
    """``[replay]`` (defaults: the thesis's C8 gains, docs/theory.md §6.3.3).

    The constrained stiffness is the design of ``[design]``
    (``K_x = k_f n n^T + k_p (I - n n^T)``, F.3); the constrained damping is
    built the same way from ``damping_normal`` and ``damping_tangent``.
    """

    free: GainSpec = field(default_factory=lambda: GainSpec(
        stiffness=4000.0, damping=60.0, inertia_scaling=(0.1274, 0.1274)),
        metadata=spec("table", sub=GainSpec))
    damping_normal: float = field(default=20.0, metadata=spec("float", minimum=0.0,
                                                              unit="N s/m"))
    damping_tangent: float = field(default=30.0, metadata=spec("float", minimum=0.0,
                                                               unit="N s/m"))
    inertia_scaling: tuple = field(default=(0.091, 0.091), metadata=spec(
        "vector", length=2, minimum=0.0, exclusive_minimum=True, scalar_ok=True,
        unit="kg m^2"))
    transition: TransitionSpec = field(
        default_factory=lambda: TransitionSpec(force_high=D.HYSTERESIS_HIGH,
                                               force_low=D.HYSTERESIS_LOW),
        metadata=spec("table", sub=TransitionSpec))
    timing: str = field(default="sampled", metadata=spec("str",
                                                         choices=("sampled", "continuous")))
    settle: float = field(default=1.0, metadata=spec("float", minimum=0.0, unit="s"))
    tail: float = field(default=1.0, metadata=spec("float", minimum=0.0, unit="s"))


@dataclass(frozen=True)
class PerturbationSpec:
    """``[[perturbation]]``: a changed environment to replay on."""

    name: str = field(metadata=spec("str"))
    offset: float = field(default=0.0, metadata=spec("float", unit="m"))
    stiffness_scale: float = field(default=1.0, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))
    tilt: float = field(default=0.0, metadata=spec("float", minimum=-45.0, maximum=45.0,
                                                   unit="deg"))
    friction: float = field(default=-1.0, metadata=spec("float", minimum=-1.0))


@dataclass(frozen=True)
class TaskScenario:
    """A whole task file (see the module docstring)."""

    task: TaskInfo = field(metadata=spec("table", sub=TaskInfo))
    demonstration: DemoSpec = field(metadata=spec("table", sub=DemoSpec))
    environment: EnvironmentSpec = field(default_factory=EnvironmentSpec,
                                         metadata=spec("table", sub=EnvironmentSpec))
    plant: PlantSpec = field(default_factory=PlantSpec, metadata=spec("table", sub=PlantSpec))
    sensors: SensorSpec = field(default_factory=SensorSpec,
                                metadata=spec("table", sub=SensorSpec))
    identification: IdentSpec = field(default_factory=IdentSpec,
                                      metadata=spec("table", sub=IdentSpec))
    design: DesignSpec = field(default_factory=DesignSpec, metadata=spec("table", sub=DesignSpec))
    replay: ReplaySpec = field(default_factory=ReplaySpec, metadata=spec("table", sub=ReplaySpec))
    perturbation: tuple = field(default=(), metadata=spec("tables", sub=PerturbationSpec))

    @property
    def name(self) -> str:
        return self.task.name

    def __post_init__(self) -> None:
        d = self.demonstration
        dur = sum(w.duration for w in d.waypoint) + 2 * d.hold
        n_demo = dur / self.task.time_step + 1
        n_replay = (dur + self.replay.tail) / self.task.time_step * (1 + len(self.perturbation))
        check_run_size(1, n_demo * TASK_BYTES_PER_DEMO_SAMPLE + n_replay * SIM_BYTES_PER_STEP,
                       n_demo * TASK_SECONDS_PER_DEMO_SAMPLE + n_replay * SIM_SECONDS_PER_STEP,
                       f"[demonstration] waypoint durations: {dur:g} s at [task] time_step "
                       f"{self.task.time_step:g} s ({n_demo:.3g} samples, "
                       f"{1 + len(self.perturbation)} replays)")


#: Memory per demonstration sample besides the replays (simulation, log, the
#: identification's per-sample output; about 2.5 kB measured), bytes.
TASK_BYTES_PER_DEMO_SAMPLE = 4000.0
#: Run time per demonstration sample besides the replays (simulation, sensor models,
#: identification, design; about 20 us measured), s.
TASK_SECONDS_PER_DEMO_SAMPLE = 4e-5


def check_reach(task: TaskScenario, where: str) -> None:
    """Every point of the demonstration within the arm's reach, before anything is simulated.

    The hand moves along straight segments between ``start`` and the
    waypoints; the arm reaches the disk of radius ``workspace_radius`` in the
    plane of the controlled axes (the third coordinate follows from the
    kinematics), so every segment stays within reach when its ends do.

    Parameters
    ----------
    task : TaskScenario
    where : str
        Names the file in messages.

    Raises
    ------
    InputError
        Naming the first point out of reach, its distance and the reach.
    """
    from impedance_pbd.pipeline._build import axis_indices, task_robot

    robot = task_robot(task)
    idx = axis_indices(task.task.axes)
    reach = robot.workspace_radius
    d = task.demonstration
    points = [("[demonstration] start", d.start)] + [
        (f"[[demonstration.waypoint]] {i + 1} position", w.position)
        for i, w in enumerate(d.waypoint)]
    for label, pt in points:
        r = sum(float(pt[i]) ** 2 for i in idx) ** 0.5
        if not r + d.tremor < reach:
            raise InputError(f"{where}: {label} {[float(v) for v in pt]} lies {r:.4g} m from "
                             f"the base in the {''.join(task.task.axes)} plane, beyond the "
                             f"{task.task.robot} arm's reach ({reach:.4g} m)")


def builtin_tasks() -> list[str]:
    """Names of the built-in task scenarios."""
    d = resources.files("impedance_pbd.pipeline") / "tasks"
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def builtin_task_text(name: str) -> str:
    """TOML text of a built-in task.

    Parameters
    ----------
    name : str
        One of :func:`builtin_tasks`.

    Returns
    -------
    str
    """
    if name not in builtin_tasks():
        raise InputError(f"unknown task scenario {name!r}; built-in: {builtin_tasks()}")
    return (resources.files("impedance_pbd.pipeline") / "tasks" / f"{name}.toml").read_text(
        encoding="utf-8")


def parse_task(text: str, where: str = "<string>") -> TaskScenario:
    """Parse and validate task TOML text (``where`` names the source in errors)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: invalid TOML ({exc})") from None
    if "task" not in data:
        raise InputError(f"{where}: not a task scenario (no [task] table); simulation "
                         f"scenarios run with 'impedance-pbd simulate'")
    from impedance_pbd.pipeline._arm_task import is_arm_task, parse_arm_task

    if is_arm_task(data):  # a 3-D task on an arm from a URDF (pipeline/_arm_task.py)
        return parse_arm_task(data, where)
    task = parse_table(TaskScenario, data, where)
    check_reach(task, where)
    return task


def load_task(source: str | Path) -> TaskScenario:
    """A built-in task by name or a task file by path.

    Parameters
    ----------
    source : str or Path

    Returns
    -------
    TaskScenario
        Validated; bad files raise :class:`~impedance_pbd.InputError` naming the
        file, table and key.
    """
    s = str(source)
    if not s.endswith(".toml") and s in builtin_tasks():
        return parse_task(builtin_task_text(s), f"{s}.toml")
    path = Path(s)
    if not path.is_file():
        raise InputError(f"{s}: no such task file or built-in task (built-in: "
                         f"{', '.join(builtin_tasks())})")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    return parse_task(text, str(path))
