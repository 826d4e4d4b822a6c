"""Constrained-motion steady state (docs/theory.md §4.5): simulation at rest vs the exact
equilibrium of (4.35)-(4.36) and the closed forms (4.50)-(4.51)."""

import dataclasses

import numpy as np
import pytest

from impedance_pbd.control import (
    ControlReference,
    apparent_stiffness,
    exact_equilibrium,
    steady_state_directional,
)
from impedance_pbd.scenarios import build_simulation, load_scenario
from impedance_pbd.simulation import simulate

N = np.array([0.0, 1.0, 0.0])
X_E = np.array([0.0, 0.49497, 0.0])


@pytest.fixture(scope="module")
def press():
    setup, init, refs = build_simulation(load_scenario("thesis-5.2-press"))
    return setup, simulate(setup, init, refs)


def test_press_at_rest_matches_the_exact_equilibrium(press):
    setup, r = press
    assert np.ptp(r.normal_force[-400:]) < 1e-4  # at rest
    eq = exact_equilibrium(setup.robot, setup.controller,
                           ControlReference(x=r.x_ref[-1], theta=r.theta_ref[-1]),
                           setup.environment, r.q[-1], r.theta[-1])
    assert eq.residual < 1e-9
    # issue: within 0.1 % (it is at solver accuracy)
    assert r.force[-1, 1] == pytest.approx(eq.force[1], rel=1e-5)
    np.testing.assert_allclose(r.x[-1], eq.x, atol=1e-8)
    np.testing.assert_allclose(r.q[-1], eq.q, atol=1e-8)


def test_press_vs_closed_form_4_51(press):
    setup, r = press
    x_cf, f_cf = steady_state_directional(r.x_ref[-1], X_E, N, 1e5, 100.0, 3e4)
    # (4.51): k_E k_f / (k_E + k_f) (x_ref - x_E) = 9.99 N for 0.1 m (thesis 5.2.2)
    assert np.linalg.norm(f_cf) == pytest.approx(apparent_stiffness(1e5, 100.0) * 0.1, rel=1e-4)
    assert apparent_stiffness(1e5, 100.0) * 0.1 == pytest.approx(9.99001, abs=1e-5)
    # the simulation is a little off (4.51), by the neglected joint deflection (docs/theory.md §4.5)
    rel = abs(r.force[-1, 1] - f_cf[1]) / abs(f_cf[1])
    assert 1e-4 < rel < 0.01
    # force on the environment points into it (-n); tangential error small but non-zero
    assert r.force[-1] @ N < 0
    assert 1e-5 < abs(r.x[-1, 0] - r.x_ref[-1, 0]) < 1e-3


@pytest.mark.parametrize("mode, spec_value", [("motor", 9.98595), ("link-plain", 9.98622)])
def test_exact_equilibrium_reproduces_spec_4_5_independent_values(press, mode, spec_value):
    # docs/theory.md §4.5: with the tip starting on the surface at q = (pi/4, -0.38028), 10 N
    # commanded: 9.98595 N with Lambda(theta), 9.98622 N with Lambda(q_bar), J(q_bar).
    setup, r = press
    cfg = dataclasses.replace(setup.controller, error_at=mode)
    x_ref = r.x_ref[0].copy()
    x_ref[1] = 0.49497 - 0.1
    th_ref = r.q_ref[-1] if mode == "motor" else r.theta_ref[-1]
    eq = exact_equilibrium(setup.robot, cfg, ControlReference(x=x_ref, theta=th_ref),
                           setup.environment, r.q[-1], r.theta[-1])
    assert -eq.force[1] == pytest.approx(spec_value, abs=2e-5)
