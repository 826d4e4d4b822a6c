"""Task scenario -> robot, environment, plant (shared by demonstration and replay)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from impedance_pbd.contact import CoulombFriction, Environment, HuntCrossley, KelvinVoigt, Plane
from impedance_pbd.errors import InputError
from impedance_pbd.pipeline._task import PerturbationSpec, TaskScenario
from impedance_pbd.robots import Robot, get_robot
from impedance_pbd.simulation import FlexibleJointPlant, MotorFriction

__all__ = ["task_robot", "task_environment", "task_plant", "axis_indices", "perturbed"]

_AXIS = {"x": 0, "y": 1, "z": 2}


def axis_indices(axes) -> tuple[int, ...]:
    """('x', 'z') -> (0, 2)."""
    return tuple(_AXIS[a] for a in axes)


def task_robot(task: TaskScenario) -> Robot:
    """The task's arm, with its gravity vector and plant overrides applied."""
    robot = get_robot(task.task.robot)
    changes = {}
    if task.task.gravity is not None:
        changes["gravity_vector"] = tuple(float(v) for v in task.task.gravity)
    if task.plant.joint_stiffness is not None:
        changes["joint_stiffness"] = np.asarray(task.plant.joint_stiffness, dtype=float)
    if task.plant.rotor_inertia is not None:
        changes["rotor_inertia"] = np.asarray(task.plant.rotor_inertia, dtype=float)
    return dataclasses.replace(robot, **changes) if changes else robot


def task_plant(task: TaskScenario) -> FlexibleJointPlant:
    """Joint damping, motor friction and torque limits of the task."""
    pl = task.plant
    return FlexibleJointPlant(
        joint_damping=np.array(pl.joint_damping),
        friction=MotorFriction(viscous=np.array(pl.viscous_friction),
                               coulomb=np.array(pl.coulomb_friction),
                               static=np.array(pl.static_friction),
                               stribeck_velocity=np.array(pl.stribeck_velocity),
                               smoothing_velocity=np.array(pl.friction_smoothing)),
        torque_limit=np.array(pl.torque_limit))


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
    point = np.asarray(e.point, dtype=float) + p.offset * n
    if p.tilt:
        idx = axis_indices(task.task.axes)
        free_axis = 3 - sum(idx)
        k = np.zeros(3)
        k[free_axis] = 1.0
        a = math.radians(p.tilt)
        # Rodrigues rotation of the normal about k
        n = n * math.cos(a) + np.cross(k, n) * math.sin(a) + k * (k @ n) * (1 - math.cos(a))
    stiff = e.stiffness * p.stiffness_scale
    damp = e.damping * p.stiffness_scale
    if e.model == "kelvin-voigt":
        law = KelvinVoigt(stiff, damp, e.unilateral)
    else:
        law = HuntCrossley(stiff, damp, e.exponent, e.unilateral)
    mu = e.friction if p.friction < 0 else p.friction
    return Environment(Plane(point, n), law, CoulombFriction(mu, e.friction_velocity))


def perturbed(task: TaskScenario) -> list[PerturbationSpec]:
    """The nominal environment followed by the task's perturbations."""
    return [PerturbationSpec(name="nominal"), *task.perturbation]
