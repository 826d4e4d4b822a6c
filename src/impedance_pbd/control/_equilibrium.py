"""Exact static equilibrium of the closed loop against a plane, (4.35)-(4.36).

At rest with a constant setpoint, no friction and a Kelvin-Voigt (or
Hunt-Crossley) surface the closed loop (4.33)-(4.34) reduces to

    g(q) = K (theta - q) + J(q)^T f_ext(q)                 (4.35)  link side
    u(theta) = K (theta - q)                               (4.36)  motor side

with ``f_ext = k_E delta n`` the static reaction of the surface (``delta`` the
penetration, (4.31)) and ``u`` the configured control input at zero velocity
(e.g. ``-J_c^T K_x (x_c(theta) - x_ref) + g_bar(theta)`` for the Cartesian
law).  Unlike the closed forms (4.44)-(4.51) this makes no approximation
``q ~ theta``; a simulation at rest must match it to solver accuracy.  The
equations also have an unstable root near the singular pose (docs/theory.md §4.5): start
from the simulated end state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import root

from impedance_pbd.control._gains import ControllerConfig, ImpedanceGains
from impedance_pbd.control._laws import ControlReference, control_input
from impedance_pbd.errors import InputError

if TYPE_CHECKING:
    from impedance_pbd.contact import Environment
    from impedance_pbd.robots._robot import Robot

__all__ = ["Equilibrium", "exact_equilibrium"]


@dataclass(frozen=True)
class Equilibrium:
    """A static equilibrium.

    Attributes
    ----------
    q, theta : array, shape (2,)
        Link and motor positions, rad.
    x : array, shape (3,)
        Tip position ``Lambda(q)``, m.
    force : array, shape (3,)
        Force the tip applies to the environment (``-f_ext``), N.
    residual : float
        Max-norm of (4.35)-(4.36) at the solution, N m.
    """

    q: np.ndarray
    theta: np.ndarray
    x: np.ndarray
    force: np.ndarray
    residual: float


def _static_reaction(environment, x: np.ndarray) -> np.ndarray:
    if environment is None or environment.law is None:
        return np.zeros(3)
    return environment.force_on_robot(x, np.zeros(3))


def exact_equilibrium(robot: Robot, config: ControllerConfig, reference: ControlReference,
                      environment: Environment | None, q0: np.ndarray, theta0: np.ndarray,
                      gains: ImpedanceGains | None = None,
                      tol: float = 1e-12) -> Equilibrium:
    """Solve (4.35)-(4.36) for ``(q, theta)`` with a root finder.

    Parameters
    ----------
    robot : Robot
    config : ControllerConfig
        Law, gravity compensation and error evaluation point; the free gains
        (masked to ``config.axes``) are used unless ``gains`` is given.
    reference : ControlReference
        Constant setpoint (velocities are ignored).
    environment : Environment or None
    q0, theta0 : array, shape (2,)
        Starting guess (e.g. the simulated end state), rad.
    gains : ImpedanceGains, optional
        Gains already masked to the controlled axes.
    tol : float
        Solver tolerance.

    Returns
    -------
    Equilibrium

    Raises
    ------
    InputError
        If the root finder does not converge.
    """
    if gains is None:
        gains, _ = config.gain_sets()
    K = np.asarray(robot.joint_stiffness, dtype=np.float64)
    ref = ControlReference(np.asarray(reference.x, dtype=np.float64), np.zeros(3),
                           np.asarray(reference.theta, dtype=np.float64), np.zeros(2),
                           np.zeros(2))

    def residual(z: np.ndarray) -> np.ndarray:
        q, th = z[:2], z[2:]
        tau = K * (th - q)
        x = robot.forward_kinematics(q)
        f_ext = _static_reaction(environment, x)
        link = robot.gravity(q) - tau - robot.jacobian(q).T @ f_ext  # (4.35)
        motor = control_input(robot, config, gains, th, np.zeros(2), ref) - tau  # (4.36)
        return np.concatenate([link, motor])

    z0 = np.concatenate([np.asarray(q0, dtype=np.float64), np.asarray(theta0, dtype=np.float64)])
    sol = root(residual, z0, method="hybr", tol=tol)
    res = float(np.max(np.abs(residual(sol.x))))
    if not sol.success and res > 1e-8:
        raise InputError(f"exact_equilibrium: root finder did not converge ({sol.message}); "
                         f"residual {res:.3g}")
    q, th = sol.x[:2], sol.x[2:]
    x = robot.forward_kinematics(q)
    return Equilibrium(q=q, theta=th, x=x, force=-_static_reaction(environment, x),
                       residual=res)
