"""Simulated kinesthetic demonstration (thesis sections 6.1, 6.3.2).

The arm runs in zero-gravity mode (its motors apply only the gravity
compensation) and a virtual hand (:mod:`impedance_pbd.pipeline._hand`) guides
the end-effector through free approach, contact (press and wipe) and free
retreat.  The recorded log is what a real set-up records: the end-effector
position from the motor encoders, ``Lambda(theta)`` (docs/theory.md §3.3), quantised by
the encoders, and the contact force from the F/T sensor with noise and bias.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impedance_pbd.control import ControllerConfig, ImpedanceGains
from impedance_pbd.defaults import IK_TOLERANCE
from impedance_pbd.errors import InputError
from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.pipeline._build import (
    axis_indices,
    on_workspace,
    task_environment,
    task_plant,
    task_robot,
)
from impedance_pbd.pipeline._hand import HandPath, human_path
from impedance_pbd.pipeline._task import TaskScenario
from impedance_pbd.signals import (
    EncoderModel,
    ForceSensorModel,
    moving_average_velocity,
    remove_tool_weight,
)
from impedance_pbd.simulation import (
    HandGuide,
    InitialState,
    ReferenceInputs,
    SimResult,
    SimulationSetup,
    simulate,
)

__all__ = ["Demonstration", "demonstrate"]


@dataclass(frozen=True)
class Demonstration:
    """A simulated demonstration.

    Attributes
    ----------
    log : DemonstrationLog
        What the sensors recorded (positions ``Lambda(theta_measured)``, m;
        force on the environment after the F/T chain of appendix D.1, N;
        extra columns ``q1, q2`` (true link angles), ``theta1, theta2``
        (encoder readings) and ``thetad1, thetad2`` (their velocity by (6.2)),
        rad and rad/s).
    sim : SimResult
        The underlying simulation (true link positions and contact force).
    hand : HandPath
        The virtual hand's path.
    contact : tuple of float
        True instants (s) at which contact was gained and finally lost.
    """

    log: DemonstrationLog
    sim: SimResult
    hand: HandPath
    contact: tuple[float, float]


def demonstrate(task: TaskScenario) -> Demonstration:
    """Run the task's simulated kinesthetic demonstration.

    Parameters
    ----------
    task : TaskScenario

    Returns
    -------
    Demonstration

    Raises
    ------
    InputError
        If the hand path leaves the arm's workspace or never makes contact.
    """
    robot = task_robot(task)
    idx = axis_indices(task.task.axes)
    names = tuple(task.task.axes)
    dt = task.task.time_step
    d = task.demonstration
    wp = np.array([d.start] + [w.position for w in d.waypoint], dtype=float)
    dur = np.array([w.duration for w in d.waypoint], dtype=float)
    hp = human_path(wp, dur, sample_time=dt, hold_start=d.hold, hold_end=d.hold,
                    speed_variation=d.speed_variation, tremor_amplitude=d.tremor, seed=d.seed)
    # initial configuration: the start point on the workspace (branch 1)
    start = on_workspace(robot, np.asarray(d.start, dtype=float), idx,
                         f"{task.name}: [demonstration] start")
    q0 = robot.inverse_kinematics(start, branch=1, tol=IK_TOLERANCE)
    hand_pos = np.zeros_like(hp.position)
    hand_pos[:, list(idx)] = hp.position[:, list(idx)]
    hand_vel = np.zeros_like(hp.velocity)
    hand_vel[:, list(idx)] = hp.velocity[:, list(idx)]
    sel = np.zeros((3, 3))
    sel[list(idx), list(idx)] = 1.0
    hand = HandGuide(stiffness=d.hand_stiffness * sel, damping=d.hand_damping * sel)
    controller = ControllerConfig(
        law="gravity", gravity=d.gravity, axes=names,
        free=ImpedanceGains(inertia_scaling=np.asarray(robot.rotor_inertia, dtype=float)))
    setup = SimulationSetup(robot=robot, controller=controller,
                            environment=task_environment(task), plant=task_plant(task),
                            hand=hand, time_step=dt)
    refs = ReferenceInputs(t=hp.t, hand_position=hand_pos, hand_velocity=hand_vel)
    sim = simulate(setup, InitialState(q=q0), refs,
                   metadata={"task": task.name, "stage": "demonstration"})
    intervals = sim.contact_intervals(0.0)
    if not intervals:
        raise InputError(f"{task.name}: the demonstration never touches the surface; move the "
                         f"[[demonstration.waypoint]] positions through it")
    s = task.sensors
    theta = sim.theta
    if s.encoder:
        theta = EncoderModel(counts_per_rev=s.counts_per_rev).measure(theta)
    position, R = robot.tip_poses(theta)  # R: the sensor's rotation from the encoders
    # F/T sensor (appendix D.1): it measures, in its own frame R(q), the contact force
    # plus the tool's weight; the chain removes the weight and maps back to the base
    # frame.  The log holds the force on the environment, the sensor the reaction on
    # the tool: f_contact_on_tool = -sim.force.
    g = np.asarray(robot.gravity_vector, dtype=float)
    g_dir = g / np.linalg.norm(g)
    R_true = robot.tip_poses(sim.q)[1]  # the sensor's true pose
    on_tool = -sim.force + s.tool_weight * g_dir
    sensor = ForceSensorModel(noise_std=s.force_noise, bias=tuple(s.force_bias),
                              seed=s.seed).measure(np.einsum("nji,nj->ni", R_true, on_tool))
    force = -remove_tool_weight(sensor, R, s.tool_weight, tuple(g_dir))
    thetad = moving_average_velocity(theta, dt, s.velocity_window)  # (6.2)
    log = DemonstrationLog(
        t=sim.t.copy(), position=position, force=force,
        extra={"q1": sim.q[:, 0], "q2": sim.q[:, 1], "theta1": theta[:, 0],
               "theta2": theta[:, 1], "thetad1": thetad[:, 0], "thetad2": thetad[:, 1]},
        source=f"{task.name} (simulated demonstration)")
    return Demonstration(log=log, sim=sim, hand=hp,
                         contact=(intervals[0][0], intervals[-1][1]))
