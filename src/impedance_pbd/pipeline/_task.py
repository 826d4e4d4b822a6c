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
                      contact), min_contact (s; shorter touches stay free),
                      approach_speed (m/s; guarded approach, 0 = off),
                      approach_band, approach_depth (m), approach_catch_up (m/s),
                      inertial_lead (bool; the setpoint leads by the arm's inertial
                      force along the demonstrated path, false = off), inertial_lead_hz
                      (Hz; low-pass of that path)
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

from dataclasses import dataclass, field
from pathlib import Path

from impedance_pbd import defaults as D
from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.config._load import Dialect
from impedance_pbd.config._validate import (
    argument_default,
    check_run_size,
    domain_default,
    spec,
)
from impedance_pbd.errors import InputError
from impedance_pbd.perception._params import EstimatorParams
from impedance_pbd.pipeline._hand import human_path
from impedance_pbd.scenarios._schema import (
    SIM_BYTES_PER_STEP,
    SIM_SECONDS_PER_STEP,
    EnvironmentSpec,
    GainSpec,
    PlantSpec,
    TransitionSpec,
)
from impedance_pbd.signals._differentiate import moving_average_velocity
from impedance_pbd.signals._sensors import EncoderModel
from impedance_pbd.simulation._plant import HandGuide

__all__ = ["TaskScenario", "load_task", "parse_task", "builtin_tasks", "builtin_task_text",
           "check_reach"]

_AXES = tuple(AXIS_NAMES)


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
    time_step: float = field(default=D.SAMPLE_TIME, metadata=spec("float", minimum=0.0,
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


# the isotropic hand of simulation.HandGuide, N/m and N s/m
_HAND_K = domain_default(HandGuide, "stiffness")[0][0]
_HAND_D = domain_default(HandGuide, "damping")[0][0]
# hold, speed variation and tremor of the human-like path: pipeline.human_path's
_HUMAN = {k: argument_default(human_path, k)
          for k in ("hold_start", "speed_variation", "tremor_amplitude")}


@dataclass(frozen=True)
class DemoSpec:
    """``[demonstration]``."""

    start: tuple = field(metadata=spec("vector", length=3, unit="m"))
    waypoint: tuple = field(metadata=spec("tables", sub=WaypointSpec))
    hold: float = field(default=_HUMAN["hold_start"], metadata=spec("float", minimum=0.0,
                                                                   unit="s"))
    hand_stiffness: float = field(default=_HAND_K, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="N/m"))
    hand_damping: float = field(default=_HAND_D, metadata=spec("float", minimum=0.0,
                                                            unit="N s/m"))
    speed_variation: float = field(default=_HUMAN["speed_variation"], metadata=spec(
        "float", minimum=0.0, maximum=0.5))
    tremor: float = field(default=_HUMAN["tremor_amplitude"], metadata=spec(
        "float", minimum=0.0, maximum=0.01, unit="m"))
    seed: int = field(default=1, metadata=spec("int", minimum=0))
    gravity: str = field(default="plain", metadata=spec("str", choices=("plain", "motor")))

    def __post_init__(self) -> None:
        if not self.waypoint:
            raise InputError("waypoint: expected at least one [[demonstration.waypoint]]")


@dataclass(frozen=True)
class SensorSpec:
    """``[sensors]``."""

    encoder: bool = field(default=True, metadata=spec("bool"))
    counts_per_rev: float = field(default=EncoderModel.counts_per_rev, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))
    force_noise: float = field(default=D.FORCE_NOISE, metadata=spec("float", minimum=0.0, unit="N"))
    force_bias: tuple = field(default=(0.0, 0.0, 0.0), metadata=spec("vector", length=3,
                                                                     unit="N"))
    seed: int = field(default=2, metadata=spec("int", minimum=0))
    velocity_window: int = field(default=argument_default(moving_average_velocity, "n"),
                                 metadata=spec("int", minimum=1))
    tool_weight: float = field(default=D.TOOL_WEIGHT, metadata=spec("float", minimum=0.0, unit="N"))


_EP = EstimatorParams


@dataclass(frozen=True)
class IdentSpec:
    """``[identification]``: the task file's names for fields of
    :class:`~impedance_pbd.perception.EstimatorParams` (``kv`` is ``K_v``, ...),
    whose defaults (the thesis's experiments, docs/theory.md §6.3) and checks
    they take; only ``prefilter_hz`` is the pipeline's own.
    """

    detector: str = field(default=_EP.detector, metadata=spec(
        "str", choices=("threshold", "model")))
    force_threshold: float = field(default=_EP.force_threshold, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="N"))
    kv: float = field(default=_EP.K_v, metadata=spec("float", minimum=0.0,
                                                     exclusive_minimum=True, unit="N/m"))
    bv: float = field(default=_EP.B_v, metadata=spec("float", minimum=0.0,
                                                     exclusive_minimum=True, unit="N s/m"))
    xh: float = field(default=_EP.X_H, metadata=spec("float", minimum=0.0,
                                                     exclusive_minimum=True, unit="m"))
    th: float = field(default=_EP.T_H, metadata=spec("float", minimum=0.0,
                                                     exclusive_minimum=True, unit="s"))
    a: float = field(default=_EP.A, metadata=spec("float", minimum=0.0,
                                                  exclusive_minimum=True))
    u: float = field(default=_EP.U, metadata=spec("float", minimum=0.0, exclusive_minimum=True))
    prefilter_hz: float = field(default=D.PREFILTER_HZ, metadata=spec("float", minimum=0.0,
                                                                      unit="Hz"))

    def __post_init__(self) -> None:
        # EstimatorParams checks the values once; the parser adds file and table
        try:
            self.params(_EP.axes, _EP.sample_time)
        except InputError as exc:
            raise InputError(str(exc)) from None

    def params(self, axes: tuple[int, ...], sample_time: float) -> EstimatorParams:
        """The estimator settings for the identified ``axes`` at ``sample_time`` (s)."""
        return EstimatorParams(axes=axes, sample_time=sample_time, K_v=self.kv, B_v=self.bv,
                               X_H=self.xh, T_H=self.th, A=self.a, U=self.u,
                               detector=self.detector, force_threshold=self.force_threshold)


@dataclass(frozen=True)
class DesignSpec:
    """``[design]``: the settings of :func:`impedance_pbd.pipeline.design_plan`.

    Defaults from :mod:`impedance_pbd.defaults` (docs/theory.md §2.10, §4.5-4.6, §5.4).

    Attributes
    ----------
    k_f, k_p : float
        Stiffness along and across the identified normal, N/m (F.3).
    position_filter_hz, force_filter_hz : float
        Cut-offs of the zero-phase smoothing of the demonstrated positions (2nd
        order) and forces (1st order), Hz.
    downsample : int or None
        Downsampling factor of the plan; ``None``: from the log's rate to
        ``defaults.PLAN_RATE_HZ`` (10 for a 1 kHz log).
    setpoint_ramp, setpoint_ramp_out : float
        Fade-in and fade-out of the (F.4) offset over each constrained span, s
        (minimum-jerk blends; 0 = the thesis's literal design; why: docs/theory.md
        §4.5, "The (F.4) offset's fade").
    merge_gap : float
        Contact segments closer than this (s; an impact's bounces) form one
        constrained span.
    min_contact : float
        Shorter spans are touches, replayed as free motion, s.
    approach_speed, approach_band, approach_depth, approach_catch_up : float
        Guarded approach (beyond the thesis; ``pipeline._design.guarded_approach``,
        docs/theory.md §4.6) from ``defaults.APPROACH_LOOKBACK`` before each
        constrained span: m/s, m, m, m/s; ``approach_speed = 0`` turns it off.
    inertial_lead : bool
        Beyond the thesis: lead each constrained setpoint by ``K_x^-1 F_in`` along
        the controlled axes (faded like the (F.4) offset), ``F_in`` the force the
        law needs to move the built-in 2-joint arm along the demonstrated path
        projected onto the identified plane (``pipeline._design.inertial_force``;
        docs/theory.md §4.6, "The inertial lead"); false = off.
    inertial_lead_hz : float
        Cut-off of that path's low-pass, Hz.
    """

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
    # guarded approach (pipeline._design.guarded_approach); 0 = off
    approach_speed: float = field(default=D.APPROACH_SPEED, metadata=spec(
        "float", minimum=0.0, unit="m/s"))
    approach_band: float = field(default=D.APPROACH_BAND, metadata=spec(
        "float", minimum=0.0, unit="m"))
    approach_depth: float = field(default=D.APPROACH_DEPTH, metadata=spec(
        "float", minimum=0.0, unit="m"))
    approach_catch_up: float = field(default=D.APPROACH_CATCH_UP, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="m/s"))
    # inertial lead of the constrained setpoint (pipeline._design.inertial_force); false = off
    inertial_lead: bool = field(default=D.INERTIAL_LEAD, metadata=spec("bool"))
    inertial_lead_hz: float = field(default=D.INERTIAL_LEAD_HZ, metadata=spec(
        "float", minimum=0.0, unit="Hz"))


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


def _finish(data: dict, task: TaskScenario | None, where: str) -> TaskScenario | None:
    if task is None:
        if "task" not in data:
            raise InputError(f"{where}: not a task scenario (no [task] table); simulation "
                             f"scenarios run with 'impedance-pbd simulate'")
        return None
    check_reach(task, where)
    return task


#: Task files (``impedance-pbd demo``), built-ins in ``pipeline/tasks``.
def _arm_variant(data: dict, where: str):
    """A 3-D task on an arm from a URDF (pipeline/_arm_task.py), or ``None``."""
    from impedance_pbd.pipeline._arm_task import is_arm_task, parse_arm_task

    return parse_arm_task(data, where) if is_arm_task(data) else None


TASK = Dialect("task", TaskScenario, "impedance_pbd.pipeline", "tasks", "task scenario",
               finish=_finish, variant=_arm_variant)


def builtin_tasks() -> list[str]:
    """Names of the built-in task scenarios."""
    return TASK.builtin_names()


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
    return TASK.builtin_text(name)


def parse_task(text: str, where: str = "<string>") -> TaskScenario:
    """Parse and validate task TOML text (``where`` names the source in errors)."""
    return TASK.parse(text, where)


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
    return TASK.load(source)
