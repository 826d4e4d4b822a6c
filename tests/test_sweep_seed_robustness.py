"""Seed robustness of the two 2-D tasks (issue 13): 8 demonstrations x 5 surfaces x 2 tasks.

Each demonstration changes both seeds of the task file (the hand path's and the sensor
noise's).  The touch-down rebound is fixed by the guarded approach of the task files
(``[design] approach_speed = 0.005`` m/s, ``pipeline._design.guarded_approach``): without it
13 of the 80 replays lost contact (11 of them within 12 ms of touch-down), with it none
loses contact at touch-down.  With the guard alone two replays on the lowered surface of
``wipe-simulation`` (seeds 2 and 6) still lost contact once, 1.6-2.2 s after touch-down,
where the wipe accelerates along the surface: the arm's inertia needs joint torques
``M(q) q_dd + C q_d`` that the Cartesian law (4.24) supplies only through ``J_c^T F``, and
along the normal the surface takes that force (up to 2.2 N) out of the contact force.  The
inertial lead of the task files (``[design] inertial_lead = true``,
``pipeline._design.inertial_force``) moves the setpoint by ``K_x^-1`` of that force: all 80
replays keep contact, the smallest mid-wipe force is 2.1 N (was 0.28 N) (README,
"Programming by demonstration").
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from impedance_pbd.pipeline import builtin_task_text, parse_task, run_task
from impedance_pbd.pipeline._design import guarded_approach, inertial_force
from impedance_pbd.robots import SimulationArm

TOUCH_DOWN = 0.3  # s after contact is first established that count as the landing


def _loss_times(fn: np.ndarray, t: np.ndarray, f_high: float, f_low: float) -> list[float]:
    """Times (s, after first exceeding f_high) of the losses the evaluation counts."""
    on, first, lost, out = False, None, None, []
    for ti, v in zip(t, fn, strict=True):
        if not on and v > f_high:
            on = True
            first = ti if first is None else first
            if lost is not None:
                out.append(lost - first)
                lost = None
        elif on and v <= f_low:
            on, lost = False, ti
    return out


@pytest.fixture(scope="module")
def rows() -> list[tuple[str, int, str, int, list[float]]]:
    out = []
    for name in ("wipe-laboratory", "wipe-simulation"):
        for seed in range(1, 9):
            text = re.sub(r"seed = \d+\n", f"seed = {seed}\n", builtin_task_text(name))
            task = parse_task(text, f"{name}-seed{seed}.toml")
            res = run_task(task)
            assert len(res.replays) == 5
            c0, c1 = max(((c["start"], c["end"]) for c in res.plan.contacts),
                         key=lambda s: s[1] - s[0])
            tr = task.replay.transition
            for r in res.replays:
                n = r.environment.plane.normal / np.linalg.norm(r.environment.plane.normal)
                sel = (r.sim.t >= c0) & (r.sim.t <= c1)
                times = _loss_times(-(r.sim.force[sel] @ n), r.sim.t[sel], tr.force_high,
                                    tr.force_low)
                assert len(times) == r.evaluation.contact_losses  # the evaluation's count
                out.append((name, seed, r.perturbation.name, r.evaluation.contact_losses,
                            times))
    assert len(out) == 80
    return out


def test_no_touch_down_rebound_in_80_replays(rows):
    rebounds = [r for r in rows if any(dt < TOUCH_DOWN for dt in r[4])]
    assert rebounds == [], f"{len(rebounds)} of 80 replays rebound at touch-down: {rebounds}"


def test_no_contact_loss_in_80_replays(rows):
    lost = [r for r in rows if r[3]]
    assert lost == [], f"{len(lost)} of 80 replays lost contact: {lost}"


def test_guarded_approach_closed_form():
    # a setpoint entering the surface at 50 mm/s along -n: inside the band [-2, +1] mm it
    # moves at the capped 5 mm/s (0.6 s), below it at the 100 mm/s catch-up until it meets
    # the designed depth (27 mm deeper by then: 0.54 s at 100 - 50 mm/s), and from then on
    # it is the designed setpoint again
    dt, v = 1e-3, 0.05
    t = np.arange(0.0, 1.4, dt)
    nrm = np.array([0.0, 1.0, 0.0])
    p_s = np.array([0.3, 0.5, 0.0])
    depth = -0.01 + v * t  # designed depth below the surface, m
    sp = p_s - depth[:, None] * nrm
    vel = np.tile(-v * nrm, (t.size, 1))
    gs, gv = guarded_approach(t, sp, vel, nrm, p_s, 0.005, 0.002, 0.001, 0.1)
    g = (p_s - gs) @ nrm
    assert np.all(g <= depth + 1e-15)
    rate = np.diff(g) / dt
    band = (g[:-1] >= -0.002 + 1e-9) & (g[:-1] < 0.001 - 1e-9)  # clear of the edges
    assert np.allclose(rate[band], 0.005, rtol=1e-9)
    assert band.sum() == pytest.approx(0.6 / dt, abs=12)  # less the step into the band
    above = g[:-1] < -0.002 - 1e-9
    assert np.allclose(rate[above], v, rtol=1e-9)
    behind = (g[:-1] >= 0.001 + 1e-9) & (g[1:] < depth[1:] - 1e-12)
    assert np.allclose(rate[behind], 0.1, rtol=1e-9)
    assert behind.sum() == pytest.approx(0.54 / dt, abs=15)
    caught = np.flatnonzero((np.abs(g - depth) < 1e-12) & (g >= 0.001))
    assert caught.size and np.array_equal(gs[caught[0]:], sp[caught[0]:])
    # the velocity reference's inward normal component is capped in the band only
    vin = -(gv @ nrm)
    assert np.allclose(vin[1:][band], 0.005) and np.allclose(vin[1:][above | behind], v)
    # tangential components untouched
    assert np.array_equal(gs[:, [0, 2]], sp[:, [0, 2]])


def _pinocchio_simulation_arm(arm: SimulationArm):
    """Appendix B's arm built in Pinocchio from the DH table B.1 and table B.2 (no gravity)."""
    pin = pytest.importorskip("pinocchio")

    def dh(d, a, alpha):  # Trans_z(d) Trans_x(a) Rot_x(alpha)
        ca, sa = math.cos(alpha), math.sin(alpha)
        return pin.SE3(np.array([[1.0, 0, 0], [0, ca, -sa], [0, sa, ca]]), np.array([a, 0, d]))

    model = pin.Model()
    f1, f2 = dh(0.0, 0.0, -math.pi / 2), dh(arm.l, arm.L, 0.0)
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(j1, f1.act(pin.Inertia(arm.m1, np.array([0, 0, arm.l1cz]),
                                                   arm.inertia_tensor_1)), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), f1, "joint2")
    model.appendBodyToJoint(j2, f2.act(pin.Inertia(arm.m2, np.array([-arm.l2cx, -arm.l2cy, 0]),
                                                   arm.inertia_tensor_2)), pin.SE3.Identity())
    tip = model.addFrame(pin.Frame("tip", j2, 0, f2, pin.FrameType.OP_FRAME))
    model.gravity = pin.Motion.Zero()
    return pin, model, tip


def test_inertial_force_equals_pinocchio_inverse_dynamics():
    # a joint path in closed form (0.7 Hz), its tip path by Pinocchio's kinematics; the lead
    # force from the tip path alone must be J_c^-T (tau + B J_c^-1 xdd_c), tau Pinocchio's
    # inverse dynamics (RNEA) without gravity and xdd its classical tip acceleration
    arm = SimulationArm()
    pin, model, tip = _pinocchio_simulation_arm(arm)
    data = model.createData()
    dt, w = 1e-3, 2 * math.pi * 0.7
    t = np.arange(0.0, 2.0, dt)
    amp, q0 = np.array([0.05, -0.08]), np.array([0.6, -0.9])
    s, c = np.sin(w * t)[:, None], np.cos(w * t)[:, None]
    q, qd, qdd = q0 + amp * s, amp * w * c, -amp * w * w * s
    b = np.array(arm.rotor_inertia)
    x = np.empty((t.size, 3))
    expect = np.zeros((t.size, 3))
    for k in range(t.size):
        pin.forwardKinematics(model, data, q[k], qd[k], qdd[k])
        pin.updateFramePlacements(model, data)
        x[k] = data.oMf[tip].translation
        xdd = pin.getFrameClassicalAcceleration(model, data, tip,
                                                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        jc = pin.computeFrameJacobian(model, data, q[k], tip,
                                      pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:2]
        tau = pin.rnea(model, data, q[k], qd[k], qdd[k])
        expect[k, :2] = np.linalg.solve(jc.T, tau + b * np.linalg.solve(jc, xdd[:2]))
    at = np.arange(0, t.size, 10)
    got = inertial_force(arm, t, x, (0, 1), b, cutoff_hz=0.0, at=at)
    scale = np.abs(expect).max()  # 4.6 N
    # central differences of the tip path: O((w dt)^2) off; one-sided at the two ends
    inner = at[1:-1]
    np.testing.assert_allclose(got[inner], expect[inner], rtol=0, atol=2e-5 * scale)
    assert np.all(got[:, 2] == 0.0)
    # the low-pass (2nd order, forward and backward, 4 Hz) passes the motion and takes a
    # 10 Hz tremor of 0.2 mm (0.8 m/s^2) down by |H|^2 = 1 / (1 + (10/4)^4)
    mid = slice(400, -400)  # clear of the filter's start-up at the (moving) ends
    clean = inertial_force(arm, t, x, (0, 1), b, 4.0, at)
    np.testing.assert_allclose(clean[mid], expect[mid], rtol=0, atol=6e-3 * scale)
    shaky = x.copy()
    shaky[:, 0] += 2e-4 * np.sin(2 * math.pi * 10.0 * t)
    raw = np.abs(inertial_force(arm, t, shaky, (0, 1), b, 0.0, at) - got)[mid].max()
    kept = np.abs(inertial_force(arm, t, shaky, (0, 1), b, 4.0, at) - clean)[mid].max()
    assert raw > 0.5 * scale  # the tremor's own inertial force is as large as the motion's
    assert kept / raw == pytest.approx(1.0 / (1.0 + 2.5**4), rel=0.03)
