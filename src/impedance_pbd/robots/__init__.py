"""Robot models: the robot interface and the thesis's two 2-DOF arms.

Glossary (thesis notation): q link positions (rad), theta motor positions
reflected to the link side (rad), K joint stiffness (N m/rad), B rotor inertia
(kg m^2), M(q) link inertia, C(q, qd) Coriolis/centrifugal matrix, g(q) gravity
torque, Lambda(q) forward kinematics, J(q) translational Jacobian (3x2).

Every arm implements the :class:`Robot` interface (single configuration,
plain numpy, SI): ``forward_kinematics(q) -> (3,)``, ``jacobian(q) -> (3, 2)``,
``inverse_kinematics(x, branch=1, tol=1e-6) -> (2,)``, ``branch_of(q)``,
``end_effector_rotation(q) -> (3, 3)``, ``mass_matrix(q) -> (2, 2)``,
``coriolis_matrix(q, qd) -> (2, 2)`` (Spong's Christoffel convention),
``velocity_product(q, qd) = C qd``, ``gravity(q) -> (2,)``,
``gravity_jacobian(q) -> (2, 2)``, ``potential_energy(q)`` (J) and
``cog_positions(q) -> (n_bodies, 3)``.  The compiled kernels in
:mod:`impedance_pbd.robots._kernels` are the simulator's versions of the same
models (``arm.arm_id``, ``arm.kernel_params()``).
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
