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
