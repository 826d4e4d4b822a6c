"""Plain-Python twin of the compiled simulator (the oracle of the tests).

Not to be confused with :mod:`impedance_pbd.simulation._references`, which
builds the reference signals the controller follows.

It uses the robots' numpy models, :meth:`Environment.force_on_robot`, the
numpy control laws of :mod:`impedance_pbd.control._laws` and the same
Dormand-Prince tableau, one step at a time.  About 10^4 times slower than the
kernel; meant for short runs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from impedance_pbd.control._gains import ImpedanceGains
from impedance_pbd.control._laws import ControlReference, control_input, motor_torque
from impedance_pbd.control._layouts import REF
from impedance_pbd.control._transition import hysteresis_step
from impedance_pbd.simulation._plant import friction_torque
from impedance_pbd.simulation._result import SimResult
from impedance_pbd.simulation._runner import (
    InitialState,
    ReferenceInputs,
    SimulationSetup,
    _metadata,
    pack_inputs,
    unpack_output,
)

__all__ = ["DORMAND_PRINCE", "dormand_prince_step", "closed_loop_derivative", "simulate_python"]

# Butcher tableau of Dormand-Prince 5(4); b = the 5th-order weights (ode5).
DORMAND_PRINCE: dict[str, Any] = {
    "c": np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0]),
    "a": [
        [],
        [1 / 5],
        [3 / 40, 9 / 40],
        [44 / 45, -56 / 15, 32 / 9],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ],
    "b": np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]),
}


def dormand_prince_step(f: Callable[[float, np.ndarray, int], np.ndarray], t: float,
                        y: np.ndarray, h: float) -> np.ndarray:
    """One fixed step of the 5th-order Dormand-Prince formula (Simulink ode5).

    Parameters
    ----------
    f : callable ``f(t, y, stage) -> dy/dt``
    t : float
    y : array, shape (n_states,)
    h : float
        Step, s.

    Returns
    -------
    y_next : array, shape (n_states,)
    """
    c, a, b = DORMAND_PRINCE["c"], DORMAND_PRINCE["a"], DORMAND_PRINCE["b"]
    k: list[np.ndarray] = []
    for i in range(6):
        yi = y + h * sum(a[i][j] * k[j] for j in range(i)) if i else y
        k.append(f(t + c[i] * h, yi, i))
    return y + h * sum(b[i] * k[i] for i in range(6))


def closed_loop_derivative(setup: SimulationSetup, y: np.ndarray, ref: np.ndarray,
                           gains: ImpedanceGains, Q: float, held_tau_m: np.ndarray | None = None
                           ) -> tuple[np.ndarray, dict[str, Any]]:
    """Derivative of the state ``y`` (10,) and the observed signals.

    ``ref`` is the reference vector (REF_NPARAM,) at this instant.  Returns
    ``(dy, obs)`` with ``obs`` a dict of ``tau, tau_m, x, xd, f_env, f_n, f_hand``.

    Parameters
    ----------
    setup : SimulationSetup
    y : array, shape (10,)
        State q, qd, theta, thetad, s, sd.
    ref : array, shape (REF_NPARAM,)
        Reference vector at this instant.
    gains : ImpedanceGains
        Gains in force.
    Q : float
        Hysteresis switch (0 or 1).
    held_tau_m : array, shape (2,), optional
        Motor torque held by a sampled controller (None: evaluate the law).
    """
    robot, env, cfg = setup.robot, setup.environment, setup.controller
    K = np.asarray(robot.joint_stiffness, dtype=np.float64)
    B = np.asarray(robot.rotor_inertia, dtype=np.float64)
    q, qd, th, thd = y[0:2], y[2:4], y[4:6], y[6:8]
    tau = K * (th - q) + setup.plant.joint_damping * (thd - qd)  # (4.3)/(4.5)
    x = robot.forward_kinematics(q)
    J = robot.jacobian(q)
    xd = J @ qd
    f_contact = env.force_on_robot(x, xd)
    f_hand = np.zeros(3)
    if setup.hand is not None:
        f_hand = (setup.hand.stiffness @ (ref[REF.slice("hand_position")] - x)
                  + setup.hand.damping @ (ref[REF.slice("hand_velocity")] - xd))
    tau_ext = J.T @ (f_contact + f_hand)  # (4.4)
    M = robot.mass_matrix(q)
    h = robot.coriolis_matrix(q, qd) @ qd
    qdd = np.linalg.solve(M, tau + tau_ext - h - robot.gravity(q))  # (4.1)
    if held_tau_m is None:
        f = REF.unpack(ref)
        cref = ControlReference(f["x_ref"], f["xd_ref"], f["theta_ref"], f["thetad_ref"],
                                f["thetadd_ref"])
        u = control_input(robot, cfg, gains, th, thd, cref)
        tau_m = motor_torque(B, gains.inertia_scaling, u, tau)  # (4.9)
    else:
        tau_m = np.asarray(held_tau_m, dtype=np.float64)
    tau_m = np.clip(tau_m, -setup.plant.torque_limit, setup.plant.torque_limit)
    thdd = (tau_m - friction_torque(setup.plant.friction, thd) - tau) / B  # (4.2)
    tr = cfg.transition
    wn, zeta = (tr.omega_n, tr.zeta) if tr is not None else (1.0, 1.0)
    sdd = wn * wn * (Q - y[8]) - 2.0 * zeta * wn * y[9]  # (5.1)
    dy = np.concatenate([qd, qdd, thd, thdd, [y[9], sdd]])
    fn = float(env.normal_force(x, xd)) if env.law is not None else 0.0
    return dy, {"tau": tau, "tau_m": tau_m, "x": x, "xd": xd, "f_env": -f_contact,
                "f_n": fn, "f_hand": f_hand}


def simulate_python(setup: SimulationSetup, initial: InitialState,
                    refs: ReferenceInputs) -> SimResult:
    """The plain-Python simulation (same inputs and result as :func:`simulate`).

    Parameters
    ----------
    setup : SimulationSetup
        Robot, controller, environment, plant and time step.
    initial : InitialState
        Initial link and motor state.
    refs : ReferenceInputs
        Reference signals on the integration grid.

    Returns
    -------
    SimResult
        Identical in layout to the compiled simulator's result (the oracle the
        compiled kernel is tested against)."""
    p = pack_inputs(setup, initial, refs)
    n, dt, R, G = p["n"], p["dt"], p["refs"], p["gains"]
    cfg = setup.controller
    sampled = cfg.timing == "sampled"
    ratio = int(p["ctrl"][7])
    Q = float(initial.phase)
    y = p["y0"].copy()
    out = np.zeros((n, 28))
    held = None

    def at(k: int, c: float) -> tuple[np.ndarray, np.ndarray]:
        r = R[k] if (c == 0.0 or k + 1 >= n) else R[k] + c * (R[k + 1] - R[k])
        if G.shape[0] == 1:
            g = G[0]
        else:
            k1 = min(k + 1, n - 1)
            g = G[k] + c * (G[k1] - G[k])
        return r, g

    for k in range(n):
        if k % ratio == 0:
            if cfg.transition is not None:
                x = setup.robot.forward_kinematics(y[0:2])
                xd = setup.robot.jacobian(y[0:2]) @ y[2:4]
                fn = float(setup.environment.normal_force(x, xd))
                Q = float(hysteresis_step(int(Q), fn, cfg.transition))
            if sampled:
                r, g = at(k, 0.0)
                gn = ImpedanceGains.from_flat(g[0] + (g[1] - g[0]) * y[8])
                _, o = closed_loop_derivative(setup, y, r, gn, Q)
                held = o["tau_m"]

        def f(t, yy, stage, k=k, Q=Q, held=held):
            c = float(DORMAND_PRINCE["c"][stage])
            r, g = at(k, c)
            gn = ImpedanceGains.from_flat(g[0] + (g[1] - g[0]) * yy[8])
            dy, o = closed_loop_derivative(setup, yy, r, gn, Q, held if sampled else None)
            if stage == 0:
                f.obs = o
            return dy

        dy0 = f(0.0, y, 0)  # observation of sample k
        o = f.obs  # type: ignore[attr-defined]  # set by f's stage-0 call just above
        out[k, 0] = k * dt
        out[k, 1:9] = y[0:8]
        out[k, 9:11] = o["tau"]
        out[k, 11:13] = o["tau_m"]
        out[k, 13:16] = o["x"]
        out[k, 16:19] = o["xd"]
        out[k, 19:22] = o["f_env"]
        out[k, 22] = o["f_n"]
        out[k, 23:26] = o["f_hand"]
        out[k, 26] = Q
        out[k, 27] = y[8]
        del dy0
        if k == n - 1:
            break
        y = dormand_prince_step(f, k * dt, y, dt)
    return unpack_output(out, p, _metadata(setup))
