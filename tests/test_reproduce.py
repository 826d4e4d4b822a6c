"""Reproduction of thesis chapter 5.2 and the 5.1 simulation.

docs/theory.md §6.2, §6.4 rows 8, 12-16.
"""

import pytest

from impedance_pbd.thesis._reproduce import THESIS_SCENARIOS, reproduce


@pytest.fixture(scope="module")
def reps():
    return {name: reproduce(name) for name in THESIS_SCENARIOS}


def test_every_criterion_holds(reps):
    for name, rep in reps.items():
        bad = {k: q for k, q in rep.summary["quantities"].items() if q.get("ok") is False}
        assert not bad, (name, bad)
        assert rep.summary["passed"]


def test_setpoint_errors_vanish_only_with_motor_side_compensation(reps):
    q = reps["thesis-5.2-setpoint"].summary["quantities"]
    # docs/theory.md §6.4 row 12: link errors -> 0 (below 1e-6 rad at the end) with g(q_bar(theta))
    assert max(q["final_link_error_motor_side_compensation"]["obtained"]) < 1e-6
    # plain g(theta) without the elasticity correction: about K^-1 g(q_d), mrad
    assert max(q["final_link_error_plain_gravity_no_offset"]["obtained"]) > 1e-3


@pytest.mark.parametrize("name", ["thesis-5.2-cartesian", "thesis-5.2-joint-approx"])
def test_tracking_errors_in_the_thesis_range(reps, name):
    # docs/theory.md §6.4 rows 13-15: max abs errors within a factor of two of the thesis's
    q = reps[name].summary["quantities"]
    for key in ("max_abs_error_x", "max_abs_error_y", "max_abs_error_z"):
        assert 0.5 <= q[key]["obtained"] / q[key]["thesis"] <= 2.0
    assert max(q["rest_error_last_0.5s"]["obtained"]) < 1e-6  # below 1 um at rest


@pytest.mark.parametrize("name", ["thesis-5.2-press", "thesis-5.2-slide"])
def test_contact_steady_state(reps, name):
    q = reps[name].summary["quantities"]
    assert q["rest_force_vs_exact_equilibrium"]["obtained"] < 1e-3  # within 0.1 %
    assert q["rest_position_vs_exact_equilibrium"]["obtained"] < 1e-4
    assert q["rest_force_vs_closed_form_4_51"]["obtained"] < 0.01  # under about 1 %
    assert 9.9 < q["rest_force"]["obtained"] < 10.0


def test_identification_demo_contact_times(reps):
    q = reps["thesis-5.1"].summary["quantities"]
    assert q["contact_gained"]["obtained"] == pytest.approx(1.96, abs=0.02)  # docs/theory.md §6.1
    assert q["contact_lost"]["obtained"] == pytest.approx(8.03, abs=0.02)
