"""Joint-torque feedback (4.9) scales motor friction's effect on tracking by B_theta / B.

With ``tau_m = B B_th^{-1} u + (I - B B_th^{-1}) tau`` the motor equation
``B thetadd + tau_f + tau = tau_m`` becomes ``B_th thetadd + (B_th / B) tau_f +
tau = u``: the friction torque reaches the outer loop divided by ``B / B_th``.
In a slow (quasi-static) motion the tracking error it causes is that torque
through the closed loop's static compliance, so the friction-induced error
shrinks by the same factor (docs/theory.md §4.8, (4.9)).  Checked on the Panda
(7 flexible joints, compiled simulator) against the closed-form ratio B/B_th,
for a friction small enough (1.7 mm RMS effect) that the motion it perturbs is
the same; the thesis's 2.2 is one of the ratios.
"""

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from impedance_pbd.control import CartesianGainsN  # noqa: E402
from impedance_pbd.robots import panda  # noqa: E402
from impedance_pbd.simulation import NLinkReferences, NLinkSetup, simulate_nlink  # noqa: E402


def _error(arm, bt, friction):
    j = arm.joints
    n = arm.dof
    if friction:
        joints = replace(j, viscous_friction=0.3 * np.ones(n),
                         coulomb_friction=0.2 * np.ones(n), smoothing_velocity=0.02 * np.ones(n))
    else:
        joints = replace(j, viscous_friction=np.zeros(n), coulomb_friction=np.zeros(n))
    arm.attach_joints(joints)
    x0, R0 = arm.end_effector_pose(arm.home)
    t = np.arange(0, 3.0, 1e-3)
    s = np.sin(2 * np.pi * 0.25 * t)  # slow: 4 s period, 3 cm amplitude
    x = x0 + np.column_stack([0.03 * s, 0.03 * (1 - np.cos(2 * np.pi * 0.25 * t)), 0 * t])
    xd = np.gradient(x, 1e-3, axis=0)
    gains = CartesianGainsN(stiffness=1000.0, damping=80.0, rotational_stiffness=60.0,
                            rotational_damping=4.0, nullspace_damping=1.0,
                            inertia_scaling=bt)
    r = simulate_nlink(NLinkSetup(arm, gains), NLinkReferences(x=x, xd=xd, rotation=R0))
    return r.x - x


@pytest.mark.parametrize("ratio", [2.2, 4.0])
def test_torque_feedback_divides_the_friction_error_by_b_over_b_theta(ratio):
    arm = panda()
    B = arm.rotor_inertia
    late = slice(1000, None)  # after the start-up transient
    effect = {}
    for bt in (B, B / ratio):
        d = _error(arm, bt, True) - _error(arm, bt, False)
        effect[float(bt[0])] = np.sqrt(np.mean(np.sum(d[late] ** 2, axis=1)))
    measured = effect[float(B[0])] / effect[float(B[0] / ratio)]
    assert effect[float(B[0])] > 1e-3  # friction matters: > 1 mm RMS without feedback
    # measured 2.18 and 3.95: the small rest is the friction-induced change of the motion
    assert measured == pytest.approx(ratio, rel=0.05)


# The thesis's arms: tests/test_torque_feedback.py (checked against the linearised
# closed loop, with the thesis's laboratory gains).
