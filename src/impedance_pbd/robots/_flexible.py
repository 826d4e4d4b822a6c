"""Flexible-joint data for n joints (thesis (4.1)-(4.5) generalised), from TOML.

Every joint i is a spring between the link position ``q_i`` and the motor
position ``theta_i`` (reflected to the link side):

* joint torque (4.3)/(4.5): ``tau_i = K_i (theta_i - q_i) + D_i (thetad_i - qd_i)``;
* link side (4.1): ``M(q) qdd + C(q, qd) qd + g(q) = tau + J^T f_ext``;
* motor side (4.2): ``B_i thetadd_i + tau_i = tau_m,i - tau_f,i(thetad_i)``, with
  ``tau_f = f_v thetad + f_c tanh(thetad / v_c)`` (viscous plus a smoothed Coulomb
  friction) and ``|tau_m,i| <= tau_max,i``.

A robot configuration file (TOML) holds the arm's URDF, its end-effector frame
and these per-joint values; :func:`load_arm_config` reads and checks it key by key
(``impedance_pbd/robots/arms/panda.toml`` is the shipped Panda).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from impedance_pbd.errors import InputError

if TYPE_CHECKING:
    from impedance_pbd.robots._urdf import UrdfArm

__all__ = ["FlexibleJoints", "ArmConfig", "load_arm_config", "motor_friction_n", "per_joint"]


def per_joint(name: str, value: Any, n: int, positive: bool = False,
              allow_inf: bool = False) -> np.ndarray:
    """``value`` as one number per joint, shape (n,): a scalar is repeated.

    Parameters
    ----------
    name : str
        Named in the error message.
    value : float or array_like, shape (n,)
    n : int
        Number of joints.
    positive : bool
        Require ``> 0`` (else ``>= 0``).
    allow_inf : bool
        Accept ``+inf`` (a torque limit of none).

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    InputError
        If the shape is wrong, a value is NaN (or infinite without ``allow_inf``) or
        negative (or zero with ``positive``).
    """
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(f"{name}: expected 1 or {n} numbers, got {np.shape(value)}")
    if np.any(np.isnan(a)) or (not allow_inf and not np.all(np.isfinite(a))):
        raise InputError(f"{name}: expected finite numbers, got {a.tolist()}")
    if np.any(a < 0.0) or (positive and np.any(a <= 0.0)):
        raise InputError(f"{name}: expected numbers {'>' if positive else '>='} 0, "
                         f"got {a.tolist()}")
    return a


@dataclass(frozen=True)
class FlexibleJoints:
    """Per-joint flexible-joint data for an n-joint arm, each of shape (n,).

    Parameters
    ----------
    stiffness : array_like, shape (n,)
        Joint stiffness K, N m/rad (> 0).
    rotor_inertia : array_like, shape (n,) or scalar
        Rotor inertia reflected to the link side B, kg m^2 (> 0).
    damping : array_like, shape (n,) or scalar
        Joint damping D of (4.5), N m s/rad (default 0).
    viscous_friction : array_like, shape (n,) or scalar
        Viscous motor friction f_v, N m s/rad (default 0).
    coulomb_friction : array_like, shape (n,) or scalar
        Coulomb motor friction f_c, N m (default 0).
    smoothing_velocity : array_like, shape (n,) or scalar
        v_c of the ``tanh`` smoothing of the Coulomb sign, rad/s (default 1e-3).
    torque_limit : array_like, shape (n,) or scalar
        Motor torque limit, N m (default inf: none).
    """

    stiffness: np.ndarray
    rotor_inertia: np.ndarray
    damping: np.ndarray = field(default_factory=lambda: np.zeros(0))
    viscous_friction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    coulomb_friction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    smoothing_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_limit: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        K = np.atleast_1d(np.asarray(self.stiffness, dtype=np.float64))
        n = K.shape[0]
        set_ = lambda k, v: object.__setattr__(self, k, v)
        set_("stiffness", per_joint("stiffness", K, n, positive=True))
        set_("rotor_inertia", per_joint("rotor_inertia", self.rotor_inertia, n, positive=True))
        defaults = {"damping": 0.0, "viscous_friction": 0.0, "coulomb_friction": 0.0,
                    "smoothing_velocity": 1e-3, "torque_limit": np.inf}
        for k, d in defaults.items():
            v = getattr(self, k)
            if np.size(v) == 0:
                v = d
            set_(k, per_joint(k, v, n, positive=k in ("smoothing_velocity", "torque_limit"),
                               allow_inf=k == "torque_limit"))

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return int(self.stiffness.shape[0])

    @property
    def friction_active(self) -> bool:
        """True when any motor-friction coefficient is non-zero."""
        return bool(np.any(self.viscous_friction) or np.any(self.coulomb_friction))

    def replace(self, **changes: Any) -> FlexibleJoints:
        """A copy with some fields replaced (same keywords as the constructor)."""
        kw = {k: getattr(self, k) for k in ("stiffness", "rotor_inertia", "damping",
                                            "viscous_friction", "coulomb_friction",
                                            "smoothing_velocity", "torque_limit")}
        kw.update(changes)
        return FlexibleJoints(**kw)


def motor_friction_n(joints: FlexibleJoints, thetad: np.ndarray) -> np.ndarray:
    """Motor friction ``tau_f = f_v thetad + f_c tanh(thetad / v_c)``, shape (n,), N m.

    Parameters
    ----------
    joints : FlexibleJoints
    thetad : ndarray, shape (n,)
        Motor velocities (link side), rad/s.
    """
    return (joints.viscous_friction * thetad
            + joints.coulomb_friction * np.tanh(thetad / joints.smoothing_velocity))


@dataclass(frozen=True)
class ArmConfig:
    """A robot configuration: where the model comes from and its flexible joints.

    Attributes
    ----------
    name : str
        Arm name.
    urdf : str
        Path of the URDF file (resolved).
    ee_frame : str
        End-effector frame.
    locked_joints : tuple of str
        Joints locked in the reduced model.
    gravity_vector : tuple of 3 floats
        m/s^2.
    joints : FlexibleJoints
        Per-joint flexible-joint data.
    home : ndarray, shape (n,) or None
        A reference configuration, rad.
    """

    name: str
    urdf: str
    ee_frame: str
    locked_joints: tuple[str, ...]
    gravity_vector: tuple[float, float, float]
    joints: FlexibleJoints
    home: np.ndarray | None = None

    def build(self) -> UrdfArm:
        """The :class:`UrdfArm` with these joints attached."""
        from impedance_pbd.robots._urdf import UrdfArm

        arm = UrdfArm(self.urdf, self.ee_frame, locked_joints=self.locked_joints,
                      gravity_vector=self.gravity_vector, name=self.name)
        if self.joints.dof != arm.dof:
            raise InputError(f"{self.name}: [joints] has {self.joints.dof} entries, the URDF "
                             f"{arm.dof} joints")
        if self.home is not None and self.home.shape != (arm.dof,):
            raise InputError(f"{self.name}: [robot] home: expected {arm.dof} numbers")
        arm.attach_joints(self.joints)
        arm.home = self.home
        return arm


_ROBOT_KEYS = {"name", "urdf", "ee_frame", "locked_joints", "gravity", "home"}
_JOINT_KEYS = {"stiffness", "rotor_inertia", "damping", "viscous_friction",
               "coulomb_friction", "smoothing_velocity", "torque_limit"}


def resolve_urdf(spec: str, base_dir: str) -> str:
    """Resolve a URDF reference: ``example-robot-data:REL`` or a path (relative to ``base_dir``).

    Parameters
    ----------
    spec : str
        ``example-robot-data:panda_description/urdf/panda.urdf`` (a file of the
        PyPI package ``example-robot-data``) or a file path.
    base_dir : str
        Directory relative paths are taken from (the configuration file's).
    """
    prefix = "example-robot-data:"
    if spec.startswith(prefix):
        from impedance_pbd.robots._panda import example_robot_data_file

        return example_robot_data_file(spec[len(prefix):])
    path = spec if os.path.isabs(spec) else os.path.join(base_dir, spec)
    if not os.path.isfile(path):
        raise InputError(f"urdf: no such file {path!r}")
    return path


def load_arm_config(source: str | os.PathLike | dict[str, Any]) -> ArmConfig:
    """Read a robot configuration (TOML) with tables ``[robot]`` and ``[joints]``.

    Parameters
    ----------
    source : str, os.PathLike or dict
        A TOML file, or its parsed content (relative URDF paths then resolve
        against the working directory).

    Returns
    -------
    ArmConfig

    Raises
    ------
    InputError
        On a missing or unknown key, a wrong type or a non-physical value,
        naming the file and key.
    """
    if isinstance(source, dict):
        doc, where, base = source, "<config>", os.getcwd()
    else:
        where = os.fspath(source)
        try:
            with open(where, "rb") as fh:
                doc = tomllib.load(fh)
        except OSError as exc:
            raise InputError(f"{where}: cannot read ({exc.strerror})") from exc
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{where}: not valid TOML: {exc}") from exc
        base = os.path.dirname(os.path.abspath(where))
    extra = set(doc) - {"robot", "joints"}
    if extra:
        raise InputError(f"{where}: unknown table(s) {sorted(extra)}; expected [robot], [joints]")
    robot = doc.get("robot")
    joints = doc.get("joints")
    if not isinstance(robot, dict) or not isinstance(joints, dict):
        raise InputError(f"{where}: expected tables [robot] and [joints]")
    for table, keys, allowed in (("robot", robot, _ROBOT_KEYS), ("joints", joints, _JOINT_KEYS)):
        bad = set(keys) - allowed
        if bad:
            raise InputError(f"{where}: [{table}] unknown key(s) {sorted(bad)}; expected "
                             f"{sorted(allowed)}")
    for key in ("urdf", "ee_frame"):
        if not isinstance(robot.get(key), str):
            raise InputError(f"{where}: [robot] {key}: expected a string")
    for key in ("stiffness", "rotor_inertia"):
        if key not in joints:
            raise InputError(f"{where}: [joints] {key}: missing")
    locked = robot.get("locked_joints", [])
    if not isinstance(locked, list) or not all(isinstance(s, str) for s in locked):
        raise InputError(f"{where}: [robot] locked_joints: expected a list of strings")
    gravity = robot.get("gravity", [0.0, 0.0, -9.81])
    try:
        g = tuple(float(v) for v in gravity)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: [robot] gravity: expected 3 numbers") from exc
    if len(g) != 3 or not all(math.isfinite(v) for v in g):
        raise InputError(f"{where}: [robot] gravity: expected 3 finite numbers")
    values = {}
    for key, v in joints.items():
        if isinstance(v, str) and v == "inf":
            v = math.inf
        if isinstance(v, list):
            v = [math.inf if x == "inf" else x for x in v]
        try:
            values[key] = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}: [joints] {key}: expected numbers") from exc
    try:
        fj = FlexibleJoints(**values)
    except InputError as exc:
        raise InputError(f"{where}: [joints] {exc}") from exc
    home = robot.get("home")
    if home is not None:
        try:
            home = np.asarray(home, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}: [robot] home: expected numbers") from exc
    return ArmConfig(name=str(robot.get("name", "urdf-arm")),
                     urdf=resolve_urdf(robot["urdf"], base), ee_frame=robot["ee_frame"],
                     locked_joints=tuple(locked), gravity_vector=g, joints=fj, home=home)
