"""Plans that generalise through movement primitives (issue 14, part 4).

Truth: the DMP's own properties (reproduction of the learned path,
translation invariance, convergence to a new goal) and the nominal replay of
the built-in wiping task.  Acceptance (issue 14): replaying the wipe task from
a start 5 cm away and on a surface shifted 3 cm in its plane gives the same
force and tangential errors (within 20 %) as the nominal replay, without a new
demonstration.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from impedance_pbd.pipeline import demonstrate, load_task, plan_from_log, replay_task
from impedance_pbd.pipeline._build import task_robot
from impedance_pbd.pipeline._primitives import (
    DMP,
    _path_configurations,
    _rotate_about,
    _sliding_direction,
    encode_plan,
    force_map,
    generalised_replay,
    plan_motion,
    read_primitives,
    write_primitives,
)

T = np.arange(0.0, 3.0 + 1e-9, 0.01)
_H = 10 * (T / 3) ** 3 - 15 * (T / 3) ** 4 + 6 * (T / 3) ** 5  # rest to rest (minimum jerk)
PATH = np.column_stack([0.1 * _H, 0.05 * np.sin(np.pi * _H) ** 2,
                        0.3 + 0.01 * np.sin(2 * np.pi * _H)])


def test_dmp_reproduces_translates_and_retargets():
    dmp = DMP.fit(T, PATH)
    x, _ = dmp.rollout(T)
    assert np.max(np.linalg.norm(x - PATH, axis=1)) < 1e-3
    d = np.array([0.03, -0.02, 0.01])
    x2, _ = dmp.rollout(T, start=PATH[0] + d, goal=PATH[-1] + d)
    np.testing.assert_allclose(x2, x + d, atol=1e-12)  # translation invariance
    g = PATH[-1] + np.array([0.05, 0.0, 0.0])
    x3, _ = dmp.rollout(T, start=PATH[0] + np.array([0.0, 0.05, 0.0]), goal=g)
    assert np.linalg.norm(x3[0] - (PATH[0] + np.array([0.0, 0.05, 0.0]))) < 1e-12
    assert np.linalg.norm(x3[-1] - g) < 2e-3  # ends at the new goal


@functools.cache
def _task():
    # the nominal surface only: the criterion compares nominal replays (the perturbed
    # surfaces would only cost time)
    task = replace(load_task("wipe-laboratory"), perturbation=())
    log = demonstrate(task).log
    ident, plan = plan_from_log(task, log)
    nominal, _ = replay_task(task, plan, log)
    return task, log, plan, nominal[0].evaluation


def test_encoding_reproduces_the_plan_and_carries_the_schedule():
    task, log, plan, _ = _task()
    prims = encode_plan(plan, plan_motion(task, log, plan))
    assert prims.reproduction_error() < 0.5e-3
    same = prims.generalise()
    np.testing.assert_array_equal(same.stiffness, plan.stiffness)
    np.testing.assert_array_equal(same.damping, plan.damping)
    np.testing.assert_array_equal(same.phase, plan.phase)
    d = np.array([-0.03, 0.0, 0.0])
    moved = prims.generalise(shift=d)
    i = prims.split
    np.testing.assert_allclose(moved.setpoint[i:], same.setpoint[i:] + d, atol=1e-12)
    for c0, c1 in zip(plan.contacts, moved.contacts, strict=True):
        np.testing.assert_allclose(np.asarray(c1["surface_point"]), c0["surface_point"] + d)


def test_primitives_file_round_trip(tmp_path):
    task, log, plan, _ = _task()
    prims = encode_plan(plan, plan_motion(task, log, plan))
    write_primitives(prims, tmp_path / "primitives.json")
    back = read_primitives(tmp_path / "primitives.json", plan)
    start = plan.setpoint[0] + np.array([0.05, 0.0, 0.0])
    np.testing.assert_allclose(back.generalise(start, [0.03, 0, 0]).setpoint,
                               prims.generalise(start, [0.03, 0, 0]).setpoint, atol=1e-12)


def _within(nominal, ev, rel):
    out = {}
    for name, a, b in (("tangential steady", nominal.position_error.steady,
                        ev.position_error.steady),
                       ("tangential rms", nominal.position_error.rms, ev.position_error.rms),
                       ("force steady", nominal.force_error.steady, ev.force_error.steady),
                       ("force rms", nominal.force_error.rms, ev.force_error.rms)):
        out[name] = (b / a - 1, abs(b / a - 1) <= rel)
    return out


START_OFFSETS = [(0.05, 0.0, 0.0), (-0.05, 0.0, 0.0), (0.0, 0.0, 0.05), (0.03, 0.0, 0.04)]


@pytest.mark.parametrize("start_offset", START_OFFSETS)
@pytest.mark.parametrize("shift_x", [-0.03, 0.0])
def test_replay_from_another_start_on_a_moved_surface(start_offset, shift_x):
    task, log, plan, nominal = _task()
    shift = np.array([shift_x, 0.0, 0.0])  # in the plane of the (horizontal) surface
    start = plan.setpoint[0] + shift + np.array(start_offset)
    r = generalised_replay(task, log, start, shift)
    ev = r["replays"][0].evaluation
    assert np.linalg.norm(r["generalised_plan"].setpoint[0] - start) < 1e-12
    res = _within(nominal, ev, 0.20)
    assert all(ok for _, ok in res.values()), res
    assert ev.contact_losses == 0


def test_replay_on_a_surface_moved_plus_3cm():
    # the arm further extended: without re-solving the setpoints for the posture the
    # normal force error was 22-28 % above nominal (README); with it, within 20 %
    task, log, plan, nominal = _task()
    shift = np.array([0.03, 0.0, 0.0])
    start = plan.setpoint[0] + shift + np.array([0.05, 0, 0])
    r = generalised_replay(task, log, start, shift)
    res = _within(nominal, r["replays"][0].evaluation, 0.20)
    assert all(ok for _, ok in res.values()), res
    # and the posture is what it corrects: the translated setpoints alone miss it
    raw = generalised_replay(task, log, start, shift, repose=False)
    res_raw = _within(nominal, raw["replays"][0].evaluation, 0.20)
    # (measured with the guarded approach: translated only, +22 % steady force error;
    # re-posed, +5 %)
    assert not res_raw["force steady"][1]
    assert abs(res["force steady"][0]) < 0.5 * abs(res_raw["force steady"][0])


def test_force_map_balances_the_joint_torques():
    # A(q) = J_c^-T J^T: the controlled-axis force whose joint torques J_c^T F_c equal
    # those of the 3-D tip force, J^T f (static balance (4.35)-(4.36)); identity on the
    # controlled components
    task, _, plan, _ = _task()
    robot = task_robot(task)
    axes = plan.controlled_axes
    q = _path_configurations(robot, plan.setpoint[::50], axes)
    A = force_map(robot, q, axes)
    f = np.random.default_rng(3).normal(size=(q.shape[0], 3))
    for k in range(q.shape[0]):
        J = robot.jacobian(q[k])
        np.testing.assert_allclose(J[list(axes)].T @ (A[k] @ f[k]), J.T @ f[k], atol=1e-12)
        np.testing.assert_allclose(A[k][:, list(axes)], np.eye(2), atol=1e-12)


def test_sliding_direction_is_the_tangent_of_the_kinematic_path():
    # truth: forward kinematics along the path that moves the tip along x on the surface
    task, _, plan, _ = _task()
    robot = task_robot(task)
    axes = plan.controlled_axes
    n = np.array([0.0, 0.0, 1.0])
    xs = np.column_stack([np.linspace(0.22, 0.33, 221), np.zeros(221), np.full(221, -0.4566)])
    q = _path_configurations(robot, xs, axes)
    p = np.array([robot.forward_kinematics(qk) for qk in q])
    tangent = np.gradient(p, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    s = _sliding_direction(robot, q, n, axes)
    np.testing.assert_allclose(np.abs(np.sum(s * tangent, axis=1))[1:-1], 1.0, atol=1e-6)
    assert np.ptp(np.degrees(np.arctan2(s[:, 1], s[:, 0]))) > 5.0  # the posture turns it
    # the rotation taking one direction to another keeps the normal part and the length
    f = np.array([[0.3, -1.2, -8.0]] * q.shape[0])
    g = _rotate_about(n, s[:1].repeat(q.shape[0], 0), s, f)
    np.testing.assert_allclose(g[:, 2], -8.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), np.linalg.norm(f, axis=1), atol=1e-12)


def test_friction_compensated_plan_generalises():
    # the friction-compensated plan moved +3 cm from a start 5 cm away keeps most of its
    # gain over the thesis's setpoints (measured: 0.17 mm and 0.18 N steady, against the
    # nominal thesis replay's 0.87 mm and 1.13 N)
    task, log, plan, nominal = _task()
    shift = np.array([0.03, 0.0, 0.0])
    r = generalised_replay(task, log, plan.setpoint[0] + shift + np.array([0.05, 0, 0]), shift,
                           friction_compensation=True)
    ev = r["replays"][0].evaluation
    assert ev.position_error.steady < 0.4 * nominal.position_error.steady
    assert ev.force_error.steady < 0.4 * nominal.force_error.steady
    # the rms holds the guarded approach's catch-up peak into the (F.4) depth (about 0.1 s,
    # up to 8 N, in both replays; docs/theory.md §4.6): measured 0.98 N against 1.58 N
    assert ev.force_error.rms < 0.7 * nominal.force_error.rms
