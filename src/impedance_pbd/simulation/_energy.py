"""Storage function of the closed loop, (4.17)-(4.21) and appendix A.

For a constant setpoint the Lyapunov function is ``V = S_q + S_theta``:

* link side (4.17), (A.5): ``S_q = 1/2 qd^T M qd + V_g(q) + U_E``, with the
  environment's stored energy ``U_E`` (``1/2 k_E delta^2`` for Kelvin-Voigt,
  ``k_E delta^(e+1)/(e+1)`` for Hunt-Crossley, ``delta`` the penetration);
* motor side (4.19), (A.1): ``S_theta = 1/2 thd^T B_th thd +
  1/2 (theta - q)^T K (theta - q) + U_c - Vbar_g(theta)``, with the controller
  potential ``U_c = 1/2 th_err^T K_th th_err`` (joint law) or
  ``1/2 x_err^T K_x x_err`` (Cartesian law, ``x_err`` at the configured
  evaluation point), and ``Vbar_g(theta) = V_g(q_bar) +
  1/2 g(q_bar)^T K^{-1} g(q_bar)`` (docs/theory.md §4.2), whose gradient is
  ``g(q_bar(theta))``; for the plain compensation ``g(theta)`` it is
  ``V_g(theta)``.

Then ``dV/dt = -thd^T D_th thd`` (4.22) or ``-xd^T D_x xd`` (A.3) minus the
environment's and the joints' damping losses: ``V`` never increases, and with
all damping zero it is conserved (the continuous controller; the sampled one
is not exactly passive, docs/theory.md §4.6).  The joint-space approximation (4.30)
has no such potential and ``law="gravity"`` none either (use the hand's work).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from impedance_pbd.contact import Environment, HuntCrossley
from impedance_pbd.control._laws import link_side_pose, static_link_position
from impedance_pbd.errors import InputError

if TYPE_CHECKING:
    from impedance_pbd.simulation._result import SimResult
    from impedance_pbd.simulation._runner import SimulationSetup

__all__ = ["storage_function", "environment_energy"]


def environment_energy(env: Environment, x: np.ndarray) -> float:
    """The environment's stored energy ``U_E`` at tip position ``x`` (m), J (4.17).

    ``1/2 k_E delta^2`` for Kelvin-Voigt, ``k_E delta^(e+1)/(e+1)`` for
    Hunt-Crossley, ``delta`` the penetration; 0 out of contact or without a law.
    """
    if env.law is None:
        return 0.0
    d = float(env.plane.penetration(x))
    if d <= 0.0:
        return 0.0
    if isinstance(env.law, HuntCrossley):
        e = env.law.exponent
        return float(env.law.stiffness * d ** (e + 1.0) / (e + 1.0))
    return float(0.5 * env.law.stiffness * d * d)


def storage_function(setup: SimulationSetup, result: SimResult) -> dict[str, np.ndarray]:
    """Evaluate the storage function along a simulation.

    Parameters
    ----------
    setup : SimulationSetup
        The setup that produced ``result`` (constant gains, no transition).
    result : SimResult

    Returns
    -------
    dict of arrays, shape (n_samples,), J
        ``link_kinetic``, ``link_gravity`` (V_g(q)), ``environment``,
        ``motor_kinetic``, ``spring``, ``controller``, ``compensation``
        (``-Vbar_g(theta)``) and their sum ``total``.
    """
    cfg = setup.controller
    if cfg.law not in ("joint", "cartesian"):
        raise InputError(f"storage_function: defined for the 'joint' and 'cartesian' laws, "
                         f"got {cfg.law!r}")
    if cfg.transition is not None:
        raise InputError("storage_function: expected constant gains (no transition)")
    robot = setup.robot
    gains, _ = cfg.gain_sets()
    K = np.asarray(robot.joint_stiffness, dtype=np.float64)
    Bt = gains.inertia_scaling
    n = result.n_samples
    out = {k: np.zeros(n) for k in ("link_kinetic", "link_gravity", "environment",
                                    "motor_kinetic", "spring", "controller", "compensation")}
    env = setup.environment
    for i in range(n):
        q, qd = result.q[i], result.qd[i]
        th, thd = result.theta[i], result.thetad[i]
        out["link_kinetic"][i] = 0.5 * qd @ robot.mass_matrix(q) @ qd
        out["link_gravity"][i] = robot.potential_energy(q)
        out["environment"][i] = environment_energy(env, result.x[i])
        out["motor_kinetic"][i] = 0.5 * thd @ (Bt * thd)
        out["spring"][i] = 0.5 * (th - q) @ (K * (th - q))
        if cfg.law == "joint":
            e = th - result.theta_ref[i]
            out["controller"][i] = 0.5 * e @ gains.stiffness_theta @ e
        else:
            xc, _ = link_side_pose(robot, th, cfg.error_at, cfg.gravity_iterations,
                                   cfg.gravity_solver)
            e = xc - result.x_ref[i]
            out["controller"][i] = 0.5 * e @ gains.stiffness_x @ e
        if cfg.gravity == "motor":
            qb = static_link_position(robot, th, cfg.gravity_iterations, cfg.gravity_solver)
            gb = robot.gravity(qb)
            out["compensation"][i] = -(robot.potential_energy(qb) + 0.5 * gb @ (gb / K))
        elif cfg.gravity == "plain":
            out["compensation"][i] = -robot.potential_energy(th)
    out["total"] = cast(np.ndarray, sum(out[k] for k in list(out)))
    return out
