"""Pipeline building blocks: the virtual hand and the replay plan's files."""

import numpy as np
import pytest

from impedance_pbd import InputError
from impedance_pbd.pipeline._hand import human_path, minimum_jerk
from impedance_pbd.pipeline._plan import GainSet, ReplayPlan, read_plan_csv, read_plan_json


def test_minimum_jerk_boundary_conditions():
    b, db = minimum_jerk(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(b, [0, 0.5, 1])
    np.testing.assert_allclose(db[[0, 2]], 0)
    assert db[1] == pytest.approx(1.875)  # peak speed 15/8 of the mean


def test_human_path_reaches_waypoints_and_velocity_is_derivative():
    wp = np.array([[0.4, 0.0, -0.40], [0.45, 0.0, -0.46], [0.35, 0.0, -0.46]])
    hp = human_path(wp, np.array([1.0, 1.5]), tremor_amplitude=2e-4, seed=3)
    for k, tw in enumerate(hp.waypoint_times):
        i = int(round(tw / 1e-3))
        np.testing.assert_allclose(hp.position[i], wp[k], atol=5e-4)  # within the tremor
    num = np.gradient(hp.position, 1e-3, axis=0)
    np.testing.assert_allclose(hp.velocity[1:-1], num[1:-1], atol=2e-3)
    np.testing.assert_allclose(hp.position[0], wp[0], atol=1e-12)
    np.testing.assert_allclose(hp.position[-1], wp[-1], atol=1e-12)


def test_human_path_is_seeded():
    wp = np.array([[0.0, 0, 0], [0.1, 0, 0]])
    a = human_path(wp, np.array([1.0]), seed=5)
    b = human_path(wp, np.array([1.0]), seed=5)
    c = human_path(wp, np.array([1.0]), seed=6)
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(a.position, c.position)


def test_human_path_rejects_bad_input():
    with pytest.raises(InputError):
        human_path(np.zeros((1, 3)), np.array([]))
    with pytest.raises(InputError):
        human_path(np.zeros((2, 3)), np.array([-1.0]))


def _plan(n=50):
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.01
    K = np.repeat(np.diag([2000.0, 2000.0, 150.0])[None], n, axis=0)
    D = np.repeat(np.diag([30.0, 30.0, 20.0])[None], n, axis=0)
    free = GainSet.diagonal((4000, 4000, 4000), (60, 60, 60), (0.1274, 0.1274))
    con = GainSet.diagonal((2000, 2000, 150), (30, 30, 20), (0.091, 0.091))
    return ReplayPlan(t=t, setpoint=rng.normal(size=(n, 3)) * 0.1 + 0.1234567890123,
                      setpoint_velocity=rng.normal(size=(n, 3)),
                      phase=(t > 0.2).astype(int), stiffness=K, damping=D,
                      free_gains=free, constrained_gains=con,
                      contacts=[{"start": 0.2, "end": 0.49, "normal": np.array([0, 0, -1.0]),
                                 "surface_point": np.array([0.4, 0.0, -0.4566])}])


def test_plan_round_trips_bit_for_bit(tmp_path):
    p = _plan()
    p.write(tmp_path)
    for q in (read_plan_json(tmp_path / "plan.json"),
              read_plan_csv(tmp_path / "plan.csv", tmp_path / "plan.json")):
        for name in ("t", "setpoint", "setpoint_velocity", "phase", "stiffness", "damping"):
            np.testing.assert_array_equal(getattr(q, name), getattr(p, name))
        np.testing.assert_array_equal(q.constrained_gains.stiffness, p.constrained_gains.stiffness)
        assert q.f_high == p.f_high and q.f_low == p.f_low
        np.testing.assert_array_equal(q.contacts[0]["normal"], p.contacts[0]["normal"])
    # same plan, same bytes
    d2 = tmp_path / "again"
    p.write(d2)
    assert (d2 / "plan.csv").read_bytes() == (tmp_path / "plan.csv").read_bytes()


def test_plan_validation():
    p = _plan()
    with pytest.raises(InputError):
        ReplayPlan(t=p.t, setpoint=p.setpoint[:-1], setpoint_velocity=p.setpoint_velocity,
                   phase=p.phase, stiffness=p.stiffness, damping=p.damping,
                   free_gains=p.free_gains, constrained_gains=p.constrained_gains)
    with pytest.raises(InputError):
        GainSet.diagonal((-1, 1, 1), (1, 1, 1), (0.1, 0.1))


def test_contact_loss_counting():
    from impedance_pbd.pipeline._evaluate import count_contact_losses

    # hysteresis 2.5 N / 0.5 N (thesis Fig. 4.4)
    assert count_contact_losses(np.array([0, 3, 5, 4, 0.0])) == 0  # final release only
    assert count_contact_losses(np.array([0, 3, 0.2, 3, 4, 0.1, 3.0])) == 2
    assert count_contact_losses(np.array([0, 3, 1.0, 3, 4, 0.0])) == 0  # stayed above f_low
    assert count_contact_losses(np.array([0, 1, 0, 2, 0, 4.0])) == 0  # touches below f_high
    assert count_contact_losses(np.zeros(5)) == 0


def test_impact_stats_on_a_known_pulse():
    from impedance_pbd.pipeline._evaluate import impact_stats

    t = np.arange(3000) * 1e-3
    f = np.where(t > 1.0, 10.0, 0.0)
    # triangular impact of height 30 N above a 10 N level, 20 ms wide at half height
    f = f + np.clip(30.0 * (1 - np.abs(t - 1.02) / 0.02), 0, None)
    st = t > 1.5
    s = impact_stats(t, f, st)
    assert s.peak == pytest.approx(40.0, abs=0.1)
    assert s.time == pytest.approx(1.02, abs=1e-3)
    assert s.steady == pytest.approx(10.0)
    assert s.duration == pytest.approx(0.02, abs=2e-3)


def test_evaluate_replay_separates_tangent_and_normal_errors():
    from impedance_pbd.pipeline._evaluate import evaluate_replay

    t = np.arange(5000) * 1e-3
    n = np.array([0.0, 0.0, -1.0])
    xd = np.column_stack([0.4 + 0.01 * t, np.zeros_like(t), -0.45 * np.ones_like(t)])
    fd = np.zeros((t.size, 3))
    contact = (t > 1) & (t < 4)
    fd[contact, 2] = 10.0  # force on the environment along -n (pressing along +z)
    xr = xd + np.array([0.002, 0.0, 0.003])  # 2 mm tangent, 3 mm normal offset
    fr = fd.copy()
    fr[contact, 2] = 9.0
    ev = evaluate_replay(t, xd, fd, xr, fr, n, (1.0, 4.0), controlled_axes=(0, 2))
    assert ev.force_error.steady == pytest.approx(1.0)
    assert ev.mean_force_demo == pytest.approx(10.0)
    assert ev.mean_force_replay == pytest.approx(9.0)
    # during contact only the tangent error counts; outside, both axes (sqrt(2^2+3^2) mm)
    assert ev.position_error.steady == pytest.approx(0.002)
    assert ev.position_error.max == pytest.approx(np.hypot(0.002, 0.003))
    assert ev.contact_losses == 0


def test_upsampled_gains_are_held_and_setpoint_interpolated():
    from impedance_pbd.pipeline import upsample_plan

    p = _plan()
    p.stiffness[p.phase == 0] = p.free_gains.stiffness  # free samples carry the free gains
    t, x, _, K, _, phase = upsample_plan(p, 1e-3)
    assert t[0] == p.t[0] and t[-1] == pytest.approx(p.t[-1])
    # every constrained 1 kHz sample has exactly the plan's constrained design, no blend
    np.testing.assert_array_equal(K[phase == 1], np.broadcast_to(p.stiffness[p.phase == 1][0],
                                                                 K[phase == 1].shape))
    # the setpoint is linear between plan samples: halfway is the mean
    k = 5  # 5 ms after plan sample 0 (10 ms spacing)
    np.testing.assert_allclose(x[k], 0.5 * (p.setpoint[0] + p.setpoint[1]), rtol=1e-12)
