"""Flexible-joint plant (docs/theory.md §3.1, (4.1)-(4.5)): options beyond the robot model.

The robot (:mod:`impedance_pbd.robots`) carries the joint stiffness ``K`` and
the reflected rotor inertia ``B``; this module adds what the thesis's
simulations leave out, each off by default: joint damping ``D`` (4.5), motor
friction ``tau_f`` (viscous, Coulomb with a smooth sign, Stribeck) and motor
torque saturation, plus the virtual hand (a spring-damper at the end-effector).

Flat kernel layout: :data:`PLANT` below, packed by
:meth:`FlexibleJointPlant.kernel_params` and read by field in
``simulation/_kernel.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from impedance_pbd._flat import FlatLayout
from impedance_pbd._geometry import psd_matrix
from impedance_pbd.errors import InputError
from impedance_pbd.robots._flexible import per_joint

if TYPE_CHECKING:
    from impedance_pbd.robots._robot import Robot

__all__ = ["MotorFriction", "FlexibleJointPlant", "HandGuide", "friction_torque",
           "PLANT", "PLANT_NPARAM"]

# Joint pairs (2 entries) are joints 1, 2; matrices row-major.
PLANT = FlatLayout("plant", (
    ("K", 2, "joint stiffness K, N m/rad"),
    ("B", 2, "rotor inertia B, kg m^2"),
    ("D", 2, "joint damping D of (4.5), N m s/rad"),
    ("viscous", 2, "viscous motor friction, N m s/rad"),
    ("coulomb", 2, "Coulomb motor friction, N m"),
    ("static", 2, "Stribeck static friction, N m"),
    ("stribeck_velocity", 2, "Stribeck velocity, rad/s"),
    ("smoothing_velocity", 2, "Coulomb smoothing velocity (tanh), rad/s"),
    ("torque_limit", 2, "motor torque limit, N m (inf = none)"),
    ("hand", 1, "virtual hand enabled (0/1)"),
    ("hand_K", 9, "hand stiffness K_h, 3x3, N/m"),
    ("hand_D", 9, "hand damping D_h, 3x3, N s/m"),
))
PLANT_NPARAM = PLANT.size
(P_K, P_B, P_D, P_VISCOUS, P_COULOMB, P_STATIC, P_STRIBECK_VELOCITY, P_SMOOTHING_VELOCITY,
 P_TORQUE_LIMIT, P_HAND, P_HAND_K, P_HAND_D) = PLANT.offsets(*(f.name for f in PLANT.fields))


@dataclass(frozen=True)
class MotorFriction:
    """Motor-side friction ``tau_f`` of (4.2), per joint.

    ``tau_f = f_v theta_dot + (f_c + (f_s - f_c) exp(-(theta_dot/v_s)^2))
    tanh(theta_dot / v_c)``: viscous, Coulomb with a smooth sign (``tanh``) and
    the Stribeck rise to the static level ``f_s`` at low speed (``f_s = 0``
    disables it).  All zero by default (the thesis's simulations).
    """

    viscous: np.ndarray = field(default_factory=lambda: np.zeros(2))  # N m s/rad
    coulomb: np.ndarray = field(default_factory=lambda: np.zeros(2))  # N m
    static: np.ndarray = field(default_factory=lambda: np.zeros(2))  # N m, Stribeck f_s
    stribeck_velocity: np.ndarray = field(
        default_factory=lambda: np.full(2, 0.01))  # rad/s, v_s
    smoothing_velocity: np.ndarray = field(
        default_factory=lambda: np.full(2, 1e-3))  # rad/s, v_c

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb", "static"):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), 2))
        for name in ("stribeck_velocity", "smoothing_velocity"):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), 2, positive=True))

    @property
    def active(self) -> bool:
        """True when any friction coefficient is non-zero."""
        return bool(np.any(self.viscous) or np.any(self.coulomb) or np.any(self.static))


def friction_torque(friction: MotorFriction, thetad: np.ndarray) -> np.ndarray:
    """Motor friction torque (N m), shape like ``thetad`` (rad/s), see :class:`MotorFriction`."""
    w = np.asarray(thetad, dtype=np.float64)
    fs = np.where(friction.static > 0.0, friction.static, friction.coulomb)
    level = friction.coulomb + (fs - friction.coulomb) * np.exp(
        -((w / friction.stribeck_velocity) ** 2))
    return friction.viscous * w + level * np.tanh(w / friction.smoothing_velocity)


@dataclass(frozen=True)
class HandGuide:
    """A virtual human hand: ``f_h = K_h (x_h - x) + D_h (xd_h - xd)`` on the end-effector.

    The path ``x_h(t)`` is a reference input of the runner; the force enters the
    link dynamics through ``J(q)^T`` like any external force (4.4).
    """

    stiffness: np.ndarray = field(default_factory=lambda: 300.0 * np.eye(3))  # N/m, K_h
    damping: np.ndarray = field(default_factory=lambda: 20.0 * np.eye(3))  # N s/m, D_h

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", psd_matrix("hand stiffness", self.stiffness, 3))
        object.__setattr__(self, "damping", psd_matrix("hand damping", self.damping, 3))


@dataclass(frozen=True)
class FlexibleJointPlant:
    """Plant options (joint damping, motor friction, torque limit); K, B come from the robot."""

    joint_damping: np.ndarray = field(default_factory=lambda: np.zeros(2))  # N m s/rad, D (4.5)
    friction: MotorFriction = field(default_factory=MotorFriction)
    torque_limit: np.ndarray = field(
        default_factory=lambda: np.full(2, np.inf))  # N m, |tau_m| <= limit

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_damping", per_joint("joint_damping", self.joint_damping, 2))
        object.__setattr__(self, "torque_limit",
                           per_joint("torque_limit", self.torque_limit, 2, positive=True,
                                     allow_inf=True))

    def kernel_params(self, robot: Robot, hand: HandGuide | None = None) -> np.ndarray:
        """Flat parameters :data:`PLANT` (PLANT_NPARAM,) for ``robot``."""
        K = np.asarray(robot.joint_stiffness, dtype=np.float64)
        B = np.asarray(robot.rotor_inertia, dtype=np.float64)
        if K.shape != (2,) or np.any(~np.isfinite(K)) or np.any(K <= 0):
            raise InputError(f"joint_stiffness: expected 2 numbers > 0, got {K.tolist()}")
        if B.shape != (2,) or np.any(~np.isfinite(B)) or np.any(B <= 0):
            raise InputError(f"rotor_inertia: expected 2 numbers > 0, got {B.tolist()}")
        f = self.friction
        return PLANT.pack(
            K=K, B=B, D=self.joint_damping, viscous=f.viscous, coulomb=f.coulomb,
            static=np.where(f.static > 0.0, f.static, f.coulomb),
            stribeck_velocity=f.stribeck_velocity, smoothing_velocity=f.smoothing_velocity,
            torque_limit=self.torque_limit, hand=0.0 if hand is None else 1.0,
            hand_K=np.zeros(9) if hand is None else hand.stiffness,
            hand_D=np.zeros(9) if hand is None else hand.damping)


def _finite(name: str, v: float) -> float:
    v = float(v)
    if not math.isfinite(v):
        raise InputError(f"{name}: expected a finite number, got {v!r}")
    return v
