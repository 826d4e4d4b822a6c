"""Joint-torque feedback (4.9) scales the effect of motor friction by B_theta B^-1 (issue 11).

Closed loop of the joint law (4.9)-(4.10) with motor friction, docs/theory.md §4.1:
``B_th(th'' - th_ref'') + D_th(th' - th_ref') + K_th(th - th_ref) + tau = g_bar - B_th B^-1 tau_f``
(4.12).  Without feedback (``B_th = B``) the friction enters whole, with it scaled
by ``B_th/B``; so the friction-induced tracking error (a run with friction minus the
same run without) shrinks by ``B/B_th``.  Known truth here is that closed form, and
its first-order correction derived below; the simulator is the public
:func:`impedance_pbd.simulation.simulate` (compiled, cached by the other tests).

Derivation of the tolerance (docs/theory.md §4.1).
Linearise about the reference: the friction torque along the reference is an
exogenous input ``tau_f(t) ~ tau_f(th_ref'(t))`` (the friction-induced error is
< 1e-3 of the motion here).  Per joint, with link inertia ``M`` and spring ``K``,
``d_th (-b w^2 + j D_th w + K_th + K) - K d_q = -(b/B) tau_f``, ``(K - M w^2) d_q = K d_th``:
the error ``d_q = -(b/B) K tau_f / den_b(w)`` with
``den_b = (-b w^2 + j D_th w + K_th + K)(K - M w^2) - K^2``.  Hence
``|d_q(B)| / |d_q(B_th)| = (B/B_th) |den_Bth| / |den_B|
= (B/B_th) (1 + (B - B_th) w^2 / K_th + O(M w^2/K, (D_th w/K_th)^2))``:
exact ``B/B_th`` in the limit of slow motion; at the 0.25 Hz motion used here the
correction is 2.4e-5 (laboratory arm) and 2.2e-4 (simulation arm), its neglected terms
1 % and 14 % of it (hence the 20 % check of the closed form below).

* Viscous friction is linear in the velocity: the ratio must equal the linearised
  model's frequency response (with M(q) and dg/dq, :func:`_linear_ratio`) within 5 %
  of the correction (measured: 0.01 % lab, 0.4 % sim), and differ from plain
  ``B/B_th`` by more than half the correction.
* Coulomb friction (smooth sign, v_c = 0.01 rad/s) is a square wave: its
  fundamental obeys the same law, but every velocity reversal is a step that rings
  the closed loop's modes, whose frequencies and damping B_th changes, so the
  transient share of the error does not scale exactly.  That share is bounded by
  the ringing time (a fraction of a second) over the half-period (2 s); the peak of the
  error sits right after a reversal: RMS ratio within 0.2 %, peak within 1 % of
  ``B/B_th`` (measured: RMS 0.008-0.02 %, peak 0.003-0.27 %).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from impedance_pbd.contact import Environment
from impedance_pbd.control import ControllerConfig, ImpedanceGains
from impedance_pbd.robots import LaboratoryArm, SimulationArm
from impedance_pbd.simulation import (
    FlexibleJointPlant,
    InitialState,
    MotorFriction,
    ReferenceInputs,
    SimulationSetup,
    motor_side_reference,
    simulate,
)

DT = 1e-3  # s, the thesis's step
F_HZ = 0.25  # Hz, joint sinusoid: slow against the closed loop (tens of rad/s)
T_SETTLE = 5.0  # s, start-up transient discarded
T_END = T_SETTLE + 2.0 / F_HZ  # two full periods measured
AMPLITUDE = np.array([0.3, 0.2])  # rad
# (robot, start q, K_theta, D_theta, B_theta): the laboratory arm with the thesis's
# free-motion experiments C1/C2 (docs/theory.md §6.3.2: K = 9000, D = 50, B_theta = B
# against 0.07); the simulation arm with S1's gains (K = 900, D = 60) and S4's B/2.
ARMS = {
    "laboratory": (LaboratoryArm, (0.2, 0.3), 9000.0, 50.0, 0.07),
    "simulation": (SimulationArm, (0.5, -0.6), 900.0, 60.0, 0.0796),
}
FRICTION = {  # N m s/rad, N m, rad/s
    "none": MotorFriction(),
    "viscous": MotorFriction(viscous=[0.3, 0.3]),
    "coulomb": MotorFriction(viscous=[0.3, 0.3], coulomb=[0.5, 0.5],
                             smoothing_velocity=[1e-2, 1e-2]),
}


@functools.cache
def _run(arm: str, b_theta: float, friction: str) -> np.ndarray:
    """Link positions q (n, 2) over the measured window, rad."""
    cls, q0, k_th, d_th, _ = ARMS[arm]
    robot = cls()
    q0 = np.asarray(q0)
    t = np.arange(int(round(T_END / DT)) + 1) * DT
    w = 2.0 * np.pi * F_HZ
    q = q0 + np.outer(np.sin(w * t), AMPLITUDE)
    qd = np.outer(w * np.cos(w * t), AMPLITUDE)
    qdd = np.outer(-w * w * np.sin(w * t), AMPLITUDE)
    th, thd, thdd = motor_side_reference(robot, q, qd, qdd)  # (4.14)
    gains = ImpedanceGains(stiffness_theta=k_th * np.eye(2), damping_theta=d_th * np.eye(2),
                           inertia_scaling=b_theta)
    plant = FlexibleJointPlant(friction=FRICTION[friction])
    setup = SimulationSetup(robot, ControllerConfig(law="joint", free=gains),
                            Environment(law=None), plant)
    r = simulate(setup, InitialState(q=q0, qd=qd[0]),
                 ReferenceInputs(t=t, theta=th, thetad=thd, thetadd=thdd, q=q))
    return r.q[t >= T_SETTLE - 1e-9][:-1]  # whole periods


def _friction_error(arm: str, b_theta: float, friction: str) -> np.ndarray:
    """Friction-induced link error (n, 2): the run with friction minus the one without, rad."""
    return _run(arm, b_theta, friction) - _run(arm, b_theta, "none")


def _ratios(arm: str, friction: str):
    B = float(ARMS[arm][0]().rotor_inertia[0])
    bt = ARMS[arm][4]
    e_b, e_bt = _friction_error(arm, B, friction), _friction_error(arm, bt, friction)
    rms = np.sqrt((e_b ** 2).mean(0) / (e_bt ** 2).mean(0))
    peak = np.abs(e_b).max(0) / np.abs(e_bt).max(0)
    return B, bt, rms, peak, e_b


def _linear_ratio(arm: str, viscous: float) -> np.ndarray:
    """|d_q(B)| / |d_q(B_th)| per joint (2,) of the model linearised at the path's centre.

    Frequency response at w of the linearised closed loop (4.1)-(4.3), (4.9)-(4.10):
    motor side ``(-b w^2 + j w D_th + K_th + K - G_bar + j w (b/B) f_v) d_th - K d_q
    = -(b/B) tau_f``, link side ``(K + G - M w^2) d_q = K d_th``, with M(q0) and
    ``G = dg/dq`` from the robot model and ``G_bar = G (I + K^-1 G)^-1`` the gradient of
    ``g(q_bar(theta))`` (5.10); the input is the friction along the reference,
    ``f_v w A`` in phase on both joints.  numpy's solve, independent of the simulator.
    """
    cls, q0, k_th, d_th, bt = ARMS[arm]
    robot = cls()
    q0 = np.asarray(q0)
    B = float(robot.rotor_inertia[0])
    K = np.diag(robot.joint_stiffness)
    M, G, eye = robot.mass_matrix(q0), robot.gravity_jacobian(q0), np.eye(2)
    G_bar = G @ np.linalg.inv(eye + np.linalg.solve(K, G))
    w = 2.0 * np.pi * F_HZ
    amp = []
    for b in (B, bt):
        z_m = (-b * w * w + 1j * w * (d_th + viscous * b / B) + k_th) * eye + K - G_bar
        A = np.block([[z_m, -K], [-K, K + G - M * w * w]])
        d = np.linalg.solve(A, np.concatenate([viscous * w * AMPLITUDE, np.zeros(2)]))
        amp.append(np.abs(d[2:]) * b / B)
    return amp[0] / amp[1]


@pytest.mark.parametrize("arm", list(ARMS))
def test_viscous_motor_friction_is_scaled_by_b_theta_over_b(arm):
    B, bt, rms, peak, e_b = _ratios(arm, "viscous")
    w = 2.0 * np.pi * F_HZ
    correction = (B - bt) * w * w / ARMS[arm][2]  # first order in w^2 (module docstring)
    linear = _linear_ratio(arm, float(FRICTION["viscous"].viscous[0]))
    assert np.abs(e_b).max() > 1e-5  # the friction's effect is resolved (rad)
    # the ratio is B/B_theta up to the slow-motion correction, which the linear model
    # gives to the few per cent the path's +-0.3 rad change of M(q), g(q) allows
    np.testing.assert_allclose(rms, linear, rtol=0.05 * correction)
    np.testing.assert_allclose(peak, linear, rtol=0.05 * correction)
    assert np.all(np.abs(rms / (B / bt) - 1.0) > 0.5 * correction)  # the correction is seen
    # and the docstring's first-order closed form holds to its neglected terms
    np.testing.assert_allclose(linear / (B / bt) - 1.0, correction, rtol=0.2)


@pytest.mark.parametrize("arm", list(ARMS))
def test_coulomb_motor_friction_is_scaled_by_b_theta_over_b(arm):
    B, bt, rms, peak, e_b = _ratios(arm, "coulomb")
    assert np.abs(e_b).max() > 5e-5  # rad
    np.testing.assert_allclose(rms, B / bt, rtol=2e-3)
    np.testing.assert_allclose(peak, B / bt, rtol=1e-2)
    if arm == "laboratory":
        # the thesis's C1/C2 (B_theta = B -> 0.07, docs/theory.md §6.3.2) measured the
        # whole tracking error falling 1.63/0.74 = 2.2x and 1.66/0.72 = 2.3x on the
        # laboratory arm (B/B_theta = 2.274); the friction-induced part falls by as much
        assert np.all((2.20 < rms) & (rms < 2.31))


# n joints (the Panda on the compiled n-joint simulator): tests/test_nlink_friction.py.
