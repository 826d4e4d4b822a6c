"""Robot models: the robot interface and the thesis's two 2-DOF arms.

Glossary (thesis notation): q link positions (rad), theta motor positions
reflected to the link side (rad), K joint stiffness (N m/rad), B rotor inertia
(kg m^2), M(q) link inertia, C(q, qd) Coriolis/centrifugal matrix, g(q) gravity
torque, Lambda(q) forward kinematics, J(q) translational Jacobian (3x2).
"""

from impedance_pbd.robots._base import Robot
from impedance_pbd.robots._laboratory_arm import LaboratoryArm
from impedance_pbd.robots._simulation_arm import SimulationArm

__all__ = ["Robot", "SimulationArm", "LaboratoryArm", "get_robot"]


def get_robot(name: str) -> Robot:
    """Return the built-in arm called ``name`` ("simulation" or "laboratory")."""
    from impedance_pbd.errors import InputError

    robots = {"simulation": SimulationArm, "laboratory": LaboratoryArm}
    if name not in robots:
        raise InputError(f"unknown robot {name!r}; expected one of {sorted(robots)}")
    return robots[name]()
