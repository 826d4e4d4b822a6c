"""The scenario file schema (TOML).  Every table is a frozen dataclass below;
:func:`~impedance_pbd.config._validate.parse_table` fills it and rejects
unknown keys, wrong types and non-physical values with one line.

Tables and keys (units in brackets; defaults in parentheses)::

    [scenario]    name, description (""), robot ("simulation" | "laboratory"),
                  duration [s], time_step [s] (0.001)
    [initial]     q [rad] (2), qd [rad/s] ([0, 0]), theta [rad] (h(q), (4.14)),
                  thetad ([0, 0]), phase (0)
    [plant]       joint_stiffness [N m/rad] (robot's), rotor_inertia [kg m^2]
                  (robot's), joint_damping [N m s/rad] (0), torque_limit [N m]
                  (inf), viscous_friction, coulomb_friction, static_friction (0),
                  stribeck_velocity (0.01), friction_smoothing (0.001)
    [environment] model ("kelvin-voigt" | "hunt-crossley" | "none"), stiffness
                  [N/m] (5e4), damping [N s/m] (25), exponent (1.5, Hunt-Crossley),
                  unilateral (true), point [m] ([0, 0.49497, 0]), normal ([0, 1, 0],
                  outward), friction (0, Coulomb mu), friction_velocity [m/s] (0.001)
    [controller]  law ("cartesian" | "joint" | "joint-approximation" | "gravity"),
                  gravity ("motor" | "plain" | "none"), gravity_iterations (5),
                  gravity_solver ("fixed-point" (5.10)-(5.11) | "newton"),
                  error_at ("link" | "link-plain" | "motor"), axes (["x","y","z"]),
                  timing ("continuous" | "sampled"), sample_time [s] (0.001)
    [controller.free] / [controller.constrained]
                  stiffness [N/m] (K_x), damping [N s/m] (D_x),
                  joint_stiffness [N m/rad] (K_theta), joint_damping [N m s/rad]
                  (D_theta), inertia_scaling [kg m^2] (B_theta, default B).
                  A matrix is a number (isotropic), a list (diagonal; for K_x,
                  D_x one entry per controlled axis, or 3) or a full matrix.
    [controller.transition]  force_high [N] (2.5), force_low [N] (0),
                  omega_n [rad/s] (30), zeta (1)       (docs/theory.md §4.6)
    [reference]   space ("cartesian" | "joint"), axes (["x","y"], specified
                  Cartesian axes, the rest from the kinematics), shape
                  ("point-to-point" (5.4) | "step"), omega_n [rad/s] (4), zeta (1),
                  motor_offset (true: theta_ref = h(q_d) (4.14)), initial (start
                  pose along the axes / joints), [[reference.step]] time [s], value,
                  omega_n (optional, this step's filter speed)
    [hand]        stiffness [N/m] (300), damping [N s/m] (20), omega_n (4),
                  zeta (1), [[hand.step]] time [s], value [m] (3)   (hand path x_h)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.config._validate import (
    argument_default,
    check_run_size,
    domain_default,
    spec,
)
from impedance_pbd.contact._models import CoulombFriction, HuntCrossley, KelvinVoigt, Plane
from impedance_pbd.control._gains import ControllerConfig, ImpedanceGains, Transition
from impedance_pbd.errors import InputError
from impedance_pbd.simulation._plant import FlexibleJointPlant, HandGuide, MotorFriction
from impedance_pbd.trajectory import point_to_point

__all__ = [
    "ScenarioInfo",
    "InitialSpec",
    "PlantSpec",
    "EnvironmentSpec",
    "GainSpec",
    "TransitionSpec",
    "ControllerSpec",
    "StepSpec",
    "ReferenceSpec",
    "HandSpec",
    "Scenario",
]

_AXES = tuple(AXIS_NAMES)

#: Memory per simulated step (the SimResult's arrays, references and the CSV/Parquet
#: writers: about 850 B measured on thesis-5.2-slide, rounded up), bytes.
SIM_BYTES_PER_STEP = 1500.0
#: Run time per simulated step including the outputs (about 1 us measured), s.
SIM_SECONDS_PER_STEP = 5e-6


@dataclass(frozen=True)
class ScenarioInfo:
    """``[scenario]``."""

    name: str = field(metadata=spec("str"))
    duration: float = field(metadata=spec("float", minimum=0.0, exclusive_minimum=True,
                                          unit="s"))
    description: str = field(default="", metadata=spec("str"))
    robot: str = field(default="simulation",
                       metadata=spec("str", choices=("simulation", "laboratory")))
    time_step: float = field(default=D.SAMPLE_TIME, metadata=spec("float", minimum=0.0,
                                                         exclusive_minimum=True, unit="s"))

    def __post_init__(self) -> None:
        if self.time_step > self.duration:
            raise InputError(f"time_step: expected <= duration ({self.duration} s), "
                             f"got {self.time_step}")
        n = self.duration / self.time_step + 1
        check_run_size(n, SIM_BYTES_PER_STEP, SIM_SECONDS_PER_STEP,
                       f"duration: {self.duration:g} s at time_step {self.time_step:g} s "
                       f"({n:.3g} steps)")


@dataclass(frozen=True)
class InitialSpec:
    """``[initial]``."""

    q: tuple = field(metadata=spec("vector", length=2, unit="rad"))
    qd: tuple = field(default=(0.0, 0.0), metadata=spec("vector", length=2, unit="rad/s"))
    theta: tuple | None = field(default=None, metadata=spec("vector", length=2, unit="rad"))
    thetad: tuple = field(default=(0.0, 0.0), metadata=spec("vector", length=2))
    phase: int = field(default=0, metadata=spec("int", minimum=0, maximum=1))


def _reraise(build) -> None:
    """Let the domain class check a table once; the parser adds file and table."""
    try:
        build()
    except InputError as exc:
        raise InputError(str(exc)) from None


_FR = MotorFriction


@dataclass(frozen=True)
class PlantSpec:
    """``[plant]`` (everything off by default, as in the thesis's simulations).

    The defaults are those of :class:`~impedance_pbd.simulation.FlexibleJointPlant`
    and :class:`~impedance_pbd.simulation.MotorFriction`, written once there.
    """

    joint_stiffness: tuple | None = field(default=None, metadata=spec(
        "vector", length=2, minimum=0.0, exclusive_minimum=True, scalar_ok=True,
        unit="N m/rad", doc="default: the robot's"))
    rotor_inertia: tuple | None = field(default=None, metadata=spec(
        "vector", length=2, minimum=0.0, exclusive_minimum=True, scalar_ok=True,
        unit="kg m^2", doc="default: the robot's"))
    joint_damping: tuple = field(default=domain_default(FlexibleJointPlant, "joint_damping"),
                                 metadata=spec("vector", length=2, minimum=0.0,
                                               scalar_ok=True))
    torque_limit: tuple = field(default=domain_default(FlexibleJointPlant, "torque_limit"),
                                metadata=spec("vector", length=2, minimum=0.0,
                                              exclusive_minimum=True, allow_inf=True,
                                              scalar_ok=True, unit="N m"))
    viscous_friction: tuple = field(default=domain_default(_FR, "viscous"), metadata=spec(
        "vector", length=2, minimum=0.0, scalar_ok=True))
    coulomb_friction: tuple = field(default=domain_default(_FR, "coulomb"), metadata=spec(
        "vector", length=2, minimum=0.0, scalar_ok=True))
    static_friction: tuple = field(default=domain_default(_FR, "static"), metadata=spec(
        "vector", length=2, minimum=0.0, scalar_ok=True))
    stribeck_velocity: tuple = field(default=domain_default(_FR, "stribeck_velocity"),
                                     metadata=spec("vector", length=2, minimum=0.0,
                                                   exclusive_minimum=True, scalar_ok=True))
    friction_smoothing: tuple = field(default=domain_default(_FR, "smoothing_velocity"),
                                      metadata=spec("vector", length=2, minimum=0.0,
                                                    exclusive_minimum=True, scalar_ok=True))

    def __post_init__(self) -> None:
        _reraise(self.plant)

    def plant(self) -> FlexibleJointPlant:
        """Joint damping, motor friction and torque limits of this table."""
        return FlexibleJointPlant(
            joint_damping=np.asarray(self.joint_damping),
            friction=MotorFriction(viscous=np.asarray(self.viscous_friction),
                                   coulomb=np.asarray(self.coulomb_friction),
                                   static=np.asarray(self.static_friction),
                                   stribeck_velocity=np.asarray(self.stribeck_velocity),
                                   smoothing_velocity=np.asarray(self.friction_smoothing)),
            torque_limit=np.asarray(self.torque_limit))


@dataclass(frozen=True)
class EnvironmentSpec:
    """``[environment]`` (absent: free space).

    The defaults are those of :class:`~impedance_pbd.contact.KelvinVoigt`,
    :class:`~impedance_pbd.contact.HuntCrossley` (exponent),
    :class:`~impedance_pbd.contact.Plane` and :class:`~impedance_pbd.contact.CoulombFriction`.
    """

    model: str = field(default="kelvin-voigt", metadata=spec(
        "str", choices=("kelvin-voigt", "hunt-crossley", "none")))
    stiffness: float = field(default=KelvinVoigt.stiffness, metadata=spec(
        "float", minimum=0.0, unit="N/m"))
    damping: float = field(default=KelvinVoigt.damping, metadata=spec(
        "float", minimum=0.0, unit="N s/m"))
    exponent: float = field(default=HuntCrossley.exponent, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))
    unilateral: bool = field(default=KelvinVoigt.unilateral, metadata=spec("bool"))
    point: tuple = field(default=domain_default(Plane, "point"), metadata=spec(
        "vector", length=3, unit="m"))
    normal: tuple = field(default=domain_default(Plane, "normal"), metadata=spec(
        "vector", length=3))
    friction: float = field(default=CoulombFriction.coefficient, metadata=spec(
        "float", minimum=0.0))
    friction_velocity: float = field(default=CoulombFriction.regularization_velocity,
                                     metadata=spec("float", minimum=0.0,
                                                   exclusive_minimum=True, unit="m/s"))

    def __post_init__(self) -> None:
        def build():
            Plane(self.point, self.normal)
            CoulombFriction(self.friction, self.friction_velocity)
            if self.model == "hunt-crossley":
                HuntCrossley(self.stiffness, self.damping, self.exponent, self.unilateral)
            else:
                KelvinVoigt(self.stiffness, self.damping, self.unilateral)

        _reraise(build)


_GAINS = ImpedanceGains


@dataclass(frozen=True)
class GainSpec:
    """``[controller.free]`` / ``[controller.constrained]``.

    The defaults are :class:`~impedance_pbd.control.ImpedanceGains`'s (zero
    gains); ``inertia_scaling`` defaults to the robot's ``B``.  The gains are
    checked once, by ``ImpedanceGains``, when the scenario is built (K_x and D_x
    need the controlled axes).
    """

    stiffness: object = field(default=domain_default(_GAINS, "stiffness_x"), metadata=spec(
        "matrix", minimum=0.0, unit="N/m"))
    damping: object = field(default=domain_default(_GAINS, "damping_x"), metadata=spec(
        "matrix", minimum=0.0, unit="N s/m"))
    joint_stiffness: object = field(default=domain_default(_GAINS, "stiffness_theta"),
                                    metadata=spec("matrix", minimum=0.0, size=2,
                                                  unit="N m/rad"))
    joint_damping: object = field(default=domain_default(_GAINS, "damping_theta"),
                                  metadata=spec("matrix", minimum=0.0, size=2,
                                                unit="N m s/rad"))
    inertia_scaling: tuple | None = field(default=None, metadata=spec(
        "vector", length=2, minimum=0.0, exclusive_minimum=True, scalar_ok=True,
        unit="kg m^2", doc="default: the robot's B"))


@dataclass(frozen=True)
class TransitionSpec:
    """``[controller.transition]`` (docs/theory.md §4.6)."""

    # defaults are the domain class's (control.Transition), written once there
    force_high: float = field(default=Transition.force_high, metadata=spec(
        "float", minimum=0.0, unit="N"))
    force_low: float = field(default=Transition.force_low, metadata=spec(
        "float", minimum=0.0, unit="N"))
    omega_n: float = field(default=Transition.omega_n, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))
    zeta: float = field(default=Transition.zeta, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))

    def __post_init__(self) -> None:
        # the domain class checks the pair (force_low <= force_high) once
        _reraise(lambda: Transition(self.force_high, self.force_low, self.omega_n, self.zeta))


_CC = ControllerConfig


@dataclass(frozen=True)
class ControllerSpec:
    """``[controller]`` (defaults: :class:`~impedance_pbd.control.ControllerConfig`'s)."""

    law: str = field(default=_CC.law, metadata=spec(
        "str", choices=("cartesian", "joint", "joint-approximation", "gravity")))
    gravity: str = field(default=_CC.gravity, metadata=spec(
        "str", choices=("motor", "plain", "none")))
    gravity_iterations: int = field(default=_CC.gravity_iterations, metadata=spec(
        "int", minimum=0, maximum=100))
    gravity_solver: str = field(default=_CC.gravity_solver, metadata=spec(
        "str", choices=("fixed-point", "newton")))
    error_at: str = field(default=_CC.error_at, metadata=spec(
        "str", choices=("link", "link-plain", "motor")))
    axes: tuple = field(default=_CC.axes, metadata=spec("strings", choices=_AXES))
    timing: str = field(default=_CC.timing, metadata=spec(
        "str", choices=("continuous", "sampled")))
    sample_time: float = field(default=_CC.sample_time, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="s"))
    free: GainSpec = field(default_factory=GainSpec, metadata=spec("table", sub=GainSpec))
    constrained: GainSpec | None = field(default=None, metadata=spec("table", sub=GainSpec))
    transition: TransitionSpec | None = field(default=None, metadata=spec(
        "table", sub=TransitionSpec))

    def __post_init__(self) -> None:
        if len(set(self.axes)) != len(self.axes) or not self.axes:
            raise InputError(f"axes: expected distinct axis names, got {list(self.axes)}")
        if (self.constrained is None) != (self.transition is None):
            raise InputError("constrained: [controller.constrained] and "
                             "[controller.transition] go together; got only one")


# filter speed and damping of the point-to-point references (5.4): trajectory.point_to_point's
_P2P = {k: argument_default(point_to_point, k) for k in ("omega_n", "zeta")}


@dataclass(frozen=True)
class StepSpec:
    """``[[reference.step]]`` / ``[[hand.step]]``: the setpoint from ``time`` on."""

    time: float = field(metadata=spec("float", minimum=0.0, unit="s"))
    value: tuple = field(metadata=spec("vector"))
    omega_n: float | None = field(default=None, metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True, unit="rad/s",
        doc="filter speed of this step (default: the table's omega_n)"))


@dataclass(frozen=True)
class ReferenceSpec:
    """``[reference]``."""

    space: str = field(default="cartesian", metadata=spec("str",
                                                          choices=("cartesian", "joint")))
    axes: tuple = field(default=("x", "y"), metadata=spec("strings", choices=_AXES))
    shape: str = field(default="point-to-point", metadata=spec(
        "str", choices=("point-to-point", "step")))
    omega_n: float = field(default=_P2P["omega_n"], metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))
    zeta: float = field(default=_P2P["zeta"], metadata=spec("float", minimum=0.0,
                                                          exclusive_minimum=True))
    motor_offset: bool = field(default=True, metadata=spec("bool"))
    initial: tuple | None = field(default=None, metadata=spec("vector"))
    step: tuple = field(default=(), metadata=spec("tables", sub=StepSpec))

    def __post_init__(self) -> None:
        d = 2 if self.space == "joint" else len(self.axes)
        if self.space == "cartesian" and (len(set(self.axes)) != len(self.axes)
                                          or len(self.axes) < 2):
            raise InputError(f"axes: expected 2 or 3 distinct axes, got {list(self.axes)}")
        if self.initial is not None and len(self.initial) != d:
            raise InputError(f"initial: expected {d} numbers, got {len(self.initial)}")
        for i, s in enumerate(self.step):
            if len(s.value) != d:
                raise InputError(f"step[{i}].value: expected {d} numbers "
                                 f"({'joints' if d == 2 and self.space == 'joint' else 'axes '}"
                                 f"{'' if self.space == 'joint' else list(self.axes)}), "
                                 f"got {len(s.value)}")
        times = [s.time for s in self.step]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise InputError(f"step: expected strictly increasing times, got {times}")


@dataclass(frozen=True)
class HandSpec:
    """``[hand]``: a virtual hand guiding the tip along filtered steps."""

    # defaults: the hand of simulation.HandGuide
    stiffness: object = field(default=domain_default(HandGuide, "stiffness"), metadata=spec(
        "matrix", minimum=0.0, size=3))
    damping: object = field(default=domain_default(HandGuide, "damping"), metadata=spec(
        "matrix", minimum=0.0, size=3))
    omega_n: float = field(default=_P2P["omega_n"], metadata=spec(
        "float", minimum=0.0, exclusive_minimum=True))
    zeta: float = field(default=_P2P["zeta"], metadata=spec("float", minimum=0.0,
                                                          exclusive_minimum=True))
    step: tuple = field(default=(), metadata=spec("tables", sub=StepSpec))

    def __post_init__(self) -> None:
        for i, s in enumerate(self.step):
            if len(s.value) != 3:
                raise InputError(f"step[{i}].value: expected 3 numbers, got {len(s.value)}")


@dataclass(frozen=True)
class Scenario:
    """A whole scenario file (top-level tables)."""

    scenario: ScenarioInfo = field(metadata=spec("table", sub=ScenarioInfo))
    initial: InitialSpec = field(metadata=spec("table", sub=InitialSpec))
    controller: ControllerSpec = field(default_factory=ControllerSpec,
                                       metadata=spec("table", sub=ControllerSpec))
    reference: ReferenceSpec = field(default_factory=ReferenceSpec,
                                     metadata=spec("table", sub=ReferenceSpec))
    plant: PlantSpec = field(default_factory=PlantSpec, metadata=spec("table", sub=PlantSpec))
    environment: EnvironmentSpec | None = field(default=None, metadata=spec(
        "table", sub=EnvironmentSpec))
    hand: HandSpec | None = field(default=None, metadata=spec("table", sub=HandSpec))
    source: str = field(default="<scenario>", compare=False)  # file name, for messages

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.scenario.name

    def __post_init__(self) -> None:
        # every Cartesian waypoint within the arm's reach, before anything is simulated
        ref = self.reference
        if ref.space != "cartesian" or len(ref.axes) != 2:
            return
        from impedance_pbd.robots import LaboratoryArm, SimulationArm

        arm = SimulationArm() if self.scenario.robot == "simulation" else LaboratoryArm()
        reach = arm.workspace_radius  # geometry only: the plant overrides do not change it
        points = ([("[reference] initial", ref.initial)] if ref.initial is not None else []) + [
            (f"[[reference.step]] {i + 1} value", st.value) for i, st in enumerate(ref.step)]
        for label, pt in points:
            r = sum(float(v) ** 2 for v in pt) ** 0.5
            if not r < reach:
                raise InputError(f"{label} {[float(v) for v in pt]}: lies {r:.4g} m from the "
                                 f"base in the {''.join(ref.axes)} plane, beyond the "
                                 f"{self.scenario.robot} arm's reach ({reach:.4g} m)")
