"""Seed robustness of the two 2-D tasks (issue 13): 8 demonstrations x 5 surfaces x 2 tasks.

Each demonstration changes both seeds of the task file (the hand path's and the sensor
noise's).  The touch-down rebound is fixed by the guarded approach of the task files
(``[design] approach_speed = 0.005`` m/s, ``pipeline._design.guarded_approach``): without it
13 of the 80 replays lost contact (11 of them within 12 ms of touch-down), with it none
loses contact at touch-down.  Two replays on the lowered surface of ``wipe-simulation``
(seeds 2 and 6) still lose contact once, 1.6-2.2 s after touch-down, in the middle of the
wipe, where the replayed force dips about 2.5 N below the demonstrated one on every surface
while the wipe decelerates and the lowered surface is pressed about 4 N less, as (6.8)
predicts (README, "Programming by demonstration"): the goal, 0 losses in 80 of 80, stays a
strict expected failure until that is fixed too.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from impedance_pbd.pipeline import builtin_task_text, parse_task, run_task
from impedance_pbd.pipeline._design import guarded_approach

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


@pytest.mark.xfail(strict=True, reason="2 of 80 replays (wipe-simulation, lowered surface, "
                                       "seeds 2 and 6) lose contact mid-wipe, 1.6-2.2 s after "
                                       "touch-down (README, Programming by demonstration)")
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
