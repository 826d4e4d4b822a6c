"""Passivity (docs/theory.md §4.7): the storage function (4.21) / (A.1)-(A.5) along simulations.

With a constant setpoint and the continuous controller, V = S_q + S_theta never
increases when there is damping, and with all damping zero it is conserved up to
the integrator's error (which shrinks at 5th order with the step).  The 1 kHz
zero-order-hold controller is not passive: with zero damping it injects energy.
"""

import numpy as np
import pytest

from impedance_pbd.contact import Environment, KelvinVoigt, Plane
from impedance_pbd.control import ControllerConfig, ImpedanceGains
from impedance_pbd.robots import SimulationArm
from impedance_pbd.simulation import (
    InitialState,
    ReferenceInputs,
    SimulationSetup,
    simulate,
    static_motor_position,
    storage_function,
)

ROBOT = SimulationArm()
Q0 = np.array([0.6, -0.5])
QD = np.array([0.8, -0.3])


def _run(law="joint", damping=0.0, env=None, timing="continuous", dt=1e-3, T=0.5,
         error_at="link"):
    if law == "joint":
        g = ImpedanceGains(stiffness_theta=900.0, damping_theta=damping, inertia_scaling=0.1592)
        cfg = ControllerConfig(law="joint", free=g, timing=timing)
    else:
        g = ImpedanceGains(stiffness_x=3000.0, damping_x=damping, inertia_scaling=0.1)
        cfg = ControllerConfig(law="cartesian", free=g, axes=("x", "y"), timing=timing,
                               error_at=error_at)
    setup = SimulationSetup(ROBOT, cfg, env or Environment(law=None), time_step=dt)
    n = int(round(T / dt)) + 1
    t = np.arange(n) * dt
    refs = ReferenceInputs(t=t, x=np.tile(ROBOT.forward_kinematics(QD), (n, 1)),
                           theta=np.tile(static_motor_position(ROBOT, QD), (n, 1)))
    r = simulate(setup, InitialState(q=Q0, qd=np.array([0.3, -0.2])), refs)
    return r, storage_function(setup, r)["total"]


def _wall(damping):
    # a ceiling the tip runs into on its way to the setpoint: environment above y_w
    y_w = ROBOT.forward_kinematics(Q0)[1] + 0.06
    return Environment(Plane(np.array([0.0, y_w, 0.0]), np.array([0.0, -1.0, 0.0])),
                       KelvinVoigt(5e4, damping))


@pytest.mark.parametrize("law, env", [("joint", None), ("cartesian", None),
                                      ("cartesian", "wall")])
def test_storage_never_increases_with_damping(law, env):
    r, V = _run(law, damping=60.0 if law == "joint" else 150.0,
                env=_wall(25.0) if env else None)
    if env:
        assert r.normal_force.max() > 10.0  # it did hit the wall
    assert V[-1] < 0.5 * V[0]
    # (4.22)/(A.3): dV/dt = -thd^T D thd <= 0 (tolerance: integrator error)
    assert np.diff(V).max() <= 1e-9 * V[0]


@pytest.mark.parametrize("law, env", [("joint", None), ("cartesian", None),
                                      ("cartesian", "wall")])
def test_storage_is_conserved_without_damping(law, env):
    drift = []
    for dt in (5e-4, 2.5e-4):
        r, V = _run(law, damping=0.0, env=_wall(0.0) if env else None, dt=dt)
        drift.append(abs(V[-1] - V[0]) / V[0])
    if env:
        assert r.normal_force.max() > 10.0
    # conserved to integrator accuracy: small and shrinking at (about) 5th order
    assert drift[1] < 1e-4
    assert drift[0] / max(drift[1], 1e-16) > 12.0


def test_exact_gradient_matters_for_passivity():
    # with J(q_bar) instead of the exact gradient the law is not a gradient field
    _, V_exact = _run("cartesian", error_at="link", dt=2.5e-4)
    _, V_plain = _run("cartesian", error_at="link-plain", dt=2.5e-4)
    d_exact = abs(V_exact[-1] - V_exact[0])
    d_plain = abs(V_plain[-1] - V_plain[0])
    assert d_plain > 20 * d_exact


def test_sampled_controller_departure_from_passivity():
    # docs/theory.md §4.6: a 1 kHz zero-order hold injects energy at order T_s
    _, Vc = _run("joint", timing="continuous", dt=5e-4, T=0.3)
    _, Vs = _run("joint", timing="sampled", dt=5e-4, T=0.3)
    gain_c = (Vc[-1] - Vc[0]) / Vc[0]
    gain_s = (Vs[-1] - Vs[0]) / Vs[0]
    assert abs(gain_c) < 1e-3
    assert gain_s > 0.1  # tens of per cent of the stored energy in 0.3 s
    # the departure is the controller's, not the integrator's: it stays with a finer step
    _, Vs2 = _run("joint", timing="sampled", dt=2.5e-4, T=0.3)
    assert (Vs2[-1] - Vs2[0]) / Vs2[0] == pytest.approx(gain_s, rel=0.05)
