"""The control laws of docs/theory.md §4 as plain numpy functions.

These are the readable reference of the compiled kernels in
:mod:`impedance_pbd.control._kernels` (tested against them) and are usable on
their own.  ``robot`` is any :class:`impedance_pbd.robots.Robot` (numpy models
``forward_kinematics``, ``jacobian``, ``gravity``, ``gravity_jacobian``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from impedance_pbd.control._gains import ControllerConfig, ImpedanceGains
from impedance_pbd.defaults import GRAVITY_ITERATIONS

if TYPE_CHECKING:
    from impedance_pbd.robots._robot import Robot

__all__ = [
    "ControlReference",
    "static_link_position",
    "motor_gravity",
    "motor_reference",
    "link_side_pose",
    "control_input",
    "motor_torque",
    "controller_torque",
]


@dataclass(frozen=True)
class ControlReference:
    """Reference values at one instant (missing entries are zero).

    Attributes
    ----------
    x, xd : array, shape (3,)
        Cartesian reference position (m) and velocity (m/s).
    theta, thetad, thetadd : array, shape (2,)
        Motor-side reference and its derivatives (rad, rad/s, rad/s^2); the
        joint laws use all three, the Cartesian law the acceleration only.
    """

    x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    xd: np.ndarray = field(default_factory=lambda: np.zeros(3))
    theta: np.ndarray = field(default_factory=lambda: np.zeros(2))
    thetad: np.ndarray = field(default_factory=lambda: np.zeros(2))
    thetadd: np.ndarray = field(default_factory=lambda: np.zeros(2))


def static_link_position(robot: Robot, theta: np.ndarray, iterations: int = GRAVITY_ITERATIONS,
                         solver: str = "fixed-point") -> np.ndarray:
    """Static link-position estimate ``q_bar(theta)`` by (5.10)-(5.11).

    ``q_hat_{n+1} = theta - K^{-1} g(q_hat_n)``, ``q_hat_0 = theta``; the
    inverse of ``h(q) = q + K^{-1} g(q)`` (4.14)-(4.15).

    Parameters
    ----------
    robot : Robot
    theta : array, shape (2,)
        Motor positions, rad.
    iterations : int
        Number of iterations n (5 in the thesis).
    solver : {"fixed-point", "newton"}
        The thesis's fixed-point iteration, or Newton steps on
        ``q + K^{-1} g(q) = theta`` from ``q = theta`` (same root).

    Returns
    -------
    q_hat : array, shape (2,), rad
    """
    theta = np.asarray(theta, dtype=np.float64)
    k = np.asarray(robot.joint_stiffness, dtype=np.float64)
    q = theta.copy()
    for _ in range(int(iterations)):
        if solver == "newton":
            A = np.eye(2) + robot.gravity_jacobian(q) / k[:, None]
            q = q - np.linalg.solve(A, q + robot.gravity(q) / k - theta)
        else:
            q = theta - robot.gravity(q) / k
    return q


def motor_gravity(robot: Robot, theta: np.ndarray, mode: str = "motor",
                  iterations: int = GRAVITY_ITERATIONS, solver: str = "fixed-point") -> np.ndarray:
    """Gravity compensation from motor positions (docs/theory.md §4.2), N m.

    ``mode="motor"``: ``g_bar(theta) = g(q_hat_n)`` (5.11); ``"plain"``:
    ``g(theta)`` (the thesis's experiments); ``"none"``: zero.

    Parameters
    ----------
    robot : Robot
    theta : array, shape (2,)
        Motor positions (link side), rad.
    mode : str
        ``"motor"``, ``"plain"`` or ``"none"``.
    iterations : int
        Iterations n of (5.11).
    solver : str
        ``"fixed-point"`` (5.11) or ``"newton"``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    if mode == "none":
        return np.zeros(2)
    if mode == "plain":
        return robot.gravity(theta)
    return robot.gravity(static_link_position(robot, theta, iterations, solver))


def motor_reference(robot: Robot, q_d: np.ndarray, qd_d: np.ndarray | None = None,
                    qdd_d: np.ndarray | None = None, eps: float = 1e-6
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Motor-side reference for a desired link trajectory: ``theta = h(q_d)`` (4.14).

    ``h(q) = q + K^{-1} g(q)``, so ``theta_dot = (I + K^{-1} G) q_dot`` and
    ``theta_ddot = (I + K^{-1} G) q_ddot + K^{-1} (dG/dt) q_dot`` with
    ``G = dg/dq``; ``dG/dt`` by a central difference along ``q_dot``.

    Parameters
    ----------
    robot : Robot
    q_d, qd_d, qdd_d : array, shape (n_samples, 2) or (2,)
        Desired link position (rad), velocity, acceleration (zeros if None).

    Returns
    -------
    theta, thetad, thetadd : arrays, same shape as ``q_d``
    """
    q = np.atleast_2d(np.asarray(q_d, dtype=np.float64))
    qd = np.zeros_like(q) if qd_d is None else np.atleast_2d(np.asarray(qd_d, dtype=np.float64))
    qdd = (np.zeros_like(q) if qdd_d is None
           else np.atleast_2d(np.asarray(qdd_d, dtype=np.float64)))
    kinv = 1.0 / np.asarray(robot.joint_stiffness, dtype=np.float64)
    th = np.empty_like(q)
    thd = np.empty_like(q)
    thdd = np.empty_like(q)
    for i in range(q.shape[0]):
        G = robot.gravity_jacobian(q[i])
        A = np.eye(2) + kinv[:, None] * G
        th[i] = q[i] + kinv * robot.gravity(q[i])
        thd[i] = A @ qd[i]
        dG = (robot.gravity_jacobian(q[i] + eps * qd[i])
              - robot.gravity_jacobian(q[i] - eps * qd[i])) / (2.0 * eps)
        thdd[i] = A @ qdd[i] + kinv * (dG @ qd[i])
    if np.ndim(q_d) == 1:
        return th[0], thd[0], thdd[0]
    return th, thd, thdd


def link_side_pose(robot: Robot, theta: np.ndarray, error_at: str = "link",
                   iterations: int = GRAVITY_ITERATIONS, solver: str = "fixed-point"
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Position and Jacobian at which the Cartesian error is evaluated (docs/theory.md §4.3).

    Parameters
    ----------
    robot : Robot
    theta : array, shape (2,)
        Motor positions, rad.
    error_at : str
        ``"link"``, ``"link-plain"`` or ``"motor"``.
    iterations : int
        Fixed-point iterations for ``q_bar(theta)``.
    solver : str
        ``"fixed-point"`` or ``"newton"``.

    Returns
    -------
    x : array, shape (3,)
        ``Lambda(theta)`` (``"motor"``) or ``Lambda(q_bar(theta))``.
    J : array, shape (3, 2)
        ``J(theta)``, ``J(q_bar)`` (``"link-plain"``) or the exact gradient of
        ``Lambda(q_bar(theta))``: ``J(q_bar) (I + K^{-1} dg/dq(q_bar))^{-1}``
        (``"link"``).
    """
    theta = np.asarray(theta, dtype=np.float64)
    if error_at == "motor":
        return robot.forward_kinematics(theta), robot.jacobian(theta)
    qb = static_link_position(robot, theta, iterations, solver)
    J = robot.jacobian(qb)
    if error_at == "link":
        kinv = 1.0 / np.asarray(robot.joint_stiffness, dtype=np.float64)
        A = np.eye(2) + kinv[:, None] * robot.gravity_jacobian(qb)
        J = J @ np.linalg.inv(A)
    return robot.forward_kinematics(qb), J


def control_input(robot: Robot, config: ControllerConfig, gains: ImpedanceGains,
                  theta: np.ndarray, thetad: np.ndarray, ref: ControlReference) -> np.ndarray:
    """The control input ``u`` of (4.10), (4.24) or (4.30), N m.

    ``gains`` must already be restricted to the controlled axes
    (:meth:`ImpedanceGains.masked`).

    Parameters
    ----------
    robot : Robot
    config : ControllerConfig
    gains : ImpedanceGains
    theta, thetad : array, shape (2,)
        Motor positions (rad) and velocities (rad/s).
    ref : ControlReference

    Returns
    -------
    u : array, shape (2,)
    """
    theta = np.asarray(theta, dtype=np.float64)
    thetad = np.asarray(thetad, dtype=np.float64)
    gbar = motor_gravity(robot, theta, config.gravity, config.gravity_iterations,
                         config.gravity_solver)
    ff = gains.inertia_scaling * np.asarray(ref.thetadd)
    if config.law == "gravity":  # zero-gravity mode
        return gbar
    if config.law == "joint":  # (4.10)
        return (-gains.stiffness_theta @ (theta - ref.theta)
                - gains.damping_theta @ (thetad - ref.thetad) + ff + gbar)
    x, J = link_side_pose(robot, theta, config.error_at, config.gravity_iterations,
                          config.gravity_solver)
    if config.law == "cartesian":  # (4.24)
        xdot = J @ thetad
        F = gains.stiffness_x @ (x - ref.x) + gains.damping_x @ (xdot - ref.xd)
        return -J.T @ F + ff + gbar
    # joint-space approximation (4.30)
    Kq = J.T @ gains.stiffness_x @ J
    return (-Kq @ (theta - ref.theta) - gains.damping_theta @ (thetad - ref.thetad)
            + ff + gbar)


def motor_torque(rotor_inertia: np.ndarray, inertia_scaling: np.ndarray, u: np.ndarray,
                 tau: np.ndarray) -> np.ndarray:
    """Torque-feedback inner law (4.9): ``tau_m = B B_th^{-1} u + (I - B B_th^{-1}) tau``.

    Parameters
    ----------
    rotor_inertia : array, shape (2,)
        B, kg m^2.
    inertia_scaling : array, shape (2,)
        B_theta, kg m^2 (0 < B_theta <= B).
    u : array, shape (2,)
        Outer-law torque, N m.
    tau : array, shape (2,)
        Measured joint torque, N m.
    """
    r = np.asarray(rotor_inertia, dtype=np.float64) / np.asarray(inertia_scaling)
    return r * u + (1.0 - r) * np.asarray(tau, dtype=np.float64)


def controller_torque(robot: Robot, config: ControllerConfig, gains: ImpedanceGains,
                      theta: np.ndarray, thetad: np.ndarray, tau: np.ndarray,
                      ref: ControlReference) -> np.ndarray:
    """Motor torque ``tau_m`` (N m) of the configured law: (4.9) around ``u``.

    ``tau`` is the measured joint torque (N m), ``K (theta - q)`` in simulation.

    Parameters
    ----------
    robot : Robot
        Arm model (kinematics, gravity, K, B).
    config : ControllerConfig
        Law, gravity compensation, error evaluation, axes.
    gains : ImpedanceGains
        Gains in force at this instant.
    theta, thetad : array, shape (2,)
        Motor position (rad) and velocity (rad/s), link side.
    tau : array, shape (2,)
        Measured joint torque, N m.
    ref : ControlReference
        Cartesian and motor-side references at this instant.
    """
    u = control_input(robot, config, gains, theta, thetad, ref)
    return motor_torque(robot.rotor_inertia, gains.inertia_scaling, u, tau)
