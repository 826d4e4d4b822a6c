"""Task scenario -> robot, environment, plant (shared by demonstration and replay)."""

from __future__ import annotations

import math

import numpy as np

from impedance_pbd.contact import Environment
from impedance_pbd.errors import InputError
from impedance_pbd.pipeline._task import PerturbationSpec, TaskScenario
from impedance_pbd.robots import Robot
from impedance_pbd.scenarios._build import environment_from_spec, plant_from_spec, robot_from_spec
from impedance_pbd.simulation import FlexibleJointPlant

__all__ = ["task_robot", "task_environment", "task_plant", "axis_indices", "perturbed",
           "on_workspace"]

_AXIS = {"x": 0, "y": 1, "z": 2}


def axis_indices(axes) -> tuple[int, ...]:
    """('x', 'z') -> (0, 2)."""
    return tuple(_AXIS[a] for a in axes)


def task_robot(task: TaskScenario) -> Robot:
    """The task's arm, with its gravity vector and plant overrides applied."""
    return robot_from_spec(task.task.robot, task.plant, task.task.gravity)


def task_plant(task: TaskScenario) -> FlexibleJointPlant:
    """Joint damping, motor friction and torque limits of the task."""
    return plant_from_spec(task.plant)


def task_environment(task: TaskScenario, perturbation: PerturbationSpec | None = None
                     ) -> Environment:
    """The demonstrated surface, or a perturbed copy of it.

    A perturbation moves the plane along its outward normal by ``offset`` (m),
    scales its stiffness (and damping) by ``stiffness_scale``, tilts its normal
    by ``tilt`` degrees about the axis perpendicular to the two controlled axes
    (through the plane's point), and may change the friction coefficient.
    """
    e = task.environment
    if e.model == "none":
        raise InputError(f"{task.name}: [environment] model: a contact task needs a surface, "
                         f"got 'none'")
    p = perturbation or PerturbationSpec(name="nominal")
    n = np.asarray(e.normal, dtype=float)
    n = n / np.linalg.norm(n)
    if p.tilt:
        k = np.zeros(3)
        k[3 - sum(axis_indices(task.task.axes))] = 1.0
        a = math.radians(p.tilt)
        # Rodrigues rotation of the normal about k
        n = n * math.cos(a) + np.cross(k, n) * math.sin(a) + k * (k @ n) * (1 - math.cos(a))
    return environment_from_spec(e, offset=p.offset, normal=n,
                                 stiffness_scale=p.stiffness_scale,
                                 friction=None if p.friction < 0 else p.friction)


def on_workspace(robot: Robot, x: np.ndarray, axes: tuple[int, ...], where: str) -> np.ndarray:
    """The point of the arm's workspace sphere with ``x``'s controlled coordinates.

    The uncontrolled coordinate follows from the kinematics; its sign is that of
    ``x``'s (negative when it is 0).

    Parameters
    ----------
    robot : Robot
    x : array, shape (3,), m
    axes : tuple of int
        The two controlled axes.
    where : str
        Names ``x`` in the error message.
    """
    other = 3 - sum(axes)
    rest = robot.workspace_radius**2 - sum(float(x[i]) ** 2 for i in axes)
    if rest < 0:
        raise InputError(f"{where} {np.round(np.asarray(x, float), 4).tolist()} is out of the "
                         f"arm's reach (workspace radius {robot.workspace_radius:.4f} m)")
    p = np.array(x, dtype=float)
    p[other] = np.copysign(np.sqrt(rest), x[other] if x[other] != 0 else -1.0)
    return p


def perturbed(task: TaskScenario) -> list[PerturbationSpec]:
    """The nominal environment followed by the task's perturbations."""
    return [PerturbationSpec(name="nominal"), *task.perturbation]
