"""Seed robustness of the two 2-D tasks (issue 13): 8 demonstrations x 5 surfaces x 2 tasks.

Each demonstration changes both seeds of the task file (the hand path's and the sensor
noise's).  The touch-down rebound is not fixed yet: 13 of the 80 replays lose contact once
for 10-20 ms right after touch-down (12 on the simulation arm; cause and the changes tried
are in the README, "Programming by demonstration").  The test asserts the goal, 0 losses in
80 of 80, and is a strict expected failure until the fix lands: it then passes and the
marker must go.
"""

from __future__ import annotations

import re

import pytest

from impedance_pbd.pipeline import builtin_task_text, parse_task, run_task


def _losses(name: str) -> list[tuple[int, str, int]]:
    out = []
    for seed in range(1, 9):
        text = re.sub(r"seed = \d+\n", f"seed = {seed}\n", builtin_task_text(name))
        res = run_task(parse_task(text, f"{name}-seed{seed}.toml"))
        assert len(res.replays) == 5
        out += [(seed, r.perturbation.name, r.evaluation.contact_losses) for r in res.replays]
    return out


@pytest.mark.xfail(strict=True, reason="touch-down rebound open: 13 of 80 replays lose "
                                       "contact (re-measured for issue 13: 12 once, 1 twice; "
                                       "README, Programming by demonstration)")
def test_no_contact_loss_in_80_replays():
    rows = _losses("wipe-laboratory") + _losses("wipe-simulation")
    assert len(rows) == 80
    lost = [r for r in rows if r[2]]
    assert lost == [], f"{len(lost)} of 80 replays lost contact: {lost}"
