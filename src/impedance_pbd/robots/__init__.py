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

Arms with n joints from a URDF: :class:`UrdfArm` (Pinocchio builds the model;
``pip install 'impedance-pbd[arms]'``), with per-joint flexible-joint data
:class:`FlexibleJoints` read from a robot configuration TOML
(:func:`load_arm_config`); :func:`panda` is the shipped Franka Emika Panda.
Their closed loop is :mod:`impedance_pbd.simulation` ``simulate_nlink``.
"""

from impedance_pbd.robots._flexible import ArmConfig, FlexibleJoints, load_arm_config
from impedance_pbd.robots._laboratory_arm import LaboratoryArm
from impedance_pbd.robots._panda import example_robot_data_file, panda
from impedance_pbd.robots._robot import Robot
from impedance_pbd.robots._simulation_arm import SimulationArm
from impedance_pbd.robots._urdf import JointLimits, UrdfArm

__all__ = ["Robot", "SimulationArm", "LaboratoryArm", "get_robot", "UrdfArm", "JointLimits",
           "FlexibleJoints", "ArmConfig", "load_arm_config", "panda",
           "example_robot_data_file"]


def get_robot(name: str) -> Robot:
    """Return the built-in arm called ``name`` ("simulation" or "laboratory")."""
    from impedance_pbd.errors import InputError

    robots = {"simulation": SimulationArm, "laboratory": LaboratoryArm}
    if name not in robots:
        raise InputError(f"unknown robot {name!r}; expected one of {sorted(robots)}")
    return robots[name]()
