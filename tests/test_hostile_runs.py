"""Runs that would be wrong or unreasonable are refused or loud (issue 8)."""

import json
import re
from types import SimpleNamespace

import numpy as np
import pytest

from impedance_pbd.cli import main
from impedance_pbd.errors import InputError
from impedance_pbd.logs import DemonstrationLog, write_log
from impedance_pbd.perception import PlaneContactScenario
from impedance_pbd.pipeline import builtin_task_text, parse_task
from impedance_pbd.pipeline._evaluate import replay_cross_checks, surface_cross_check
from impedance_pbd.scenarios import builtin_text, parse_scenario


def _run(argv):
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("duration", ["1e9", "2e5"])
def test_enormous_scenario_duration_is_refused_with_the_estimate(duration):
    text = re.sub(r"duration = [0-9.e]+", f"duration = {duration}",
                  builtin_text("thesis-5.2-press"), count=1)
    with pytest.raises(InputError, match=r"duration: .* would need [0-9.e+]+ [TG]iB / [0-9.e+]+ "
                                         r"(h|min); the limit is") as exc:
        parse_scenario(text, "big.toml")
    assert str(exc.value).startswith("big.toml: [scenario] duration")
    parse_scenario(builtin_text("thesis-5.2-press"), "ok.toml")  # the built-in one is fine


def test_task_duration_limit_and_environment_override(monkeypatch):
    text = builtin_task_text("wipe-laboratory").replace("duration = 1.5", "duration = 1e9", 1)
    with pytest.raises(InputError, match=r"waypoint durations: .* would need .*TiB"):
        parse_task(text, "big.toml")
    small = builtin_task_text("wipe-laboratory").replace("duration = 1.5", "duration = 500", 1)
    parse_task(small, "ok.toml")
    monkeypatch.setenv("IMPEDANCE_PBD_MAX_MEMORY_GB", "0.1")
    with pytest.raises(InputError, match=r"the limit is 102 MiB"):
        parse_task(small, "ok.toml")
    monkeypatch.setenv("IMPEDANCE_PBD_MAX_MEMORY_GB", "lots")
    with pytest.raises(InputError, match="IMPEDANCE_PBD_MAX_MEMORY_GB: expected a positive"):
        parse_task(small, "ok.toml")


def test_every_waypoint_and_reference_step_is_checked_against_the_reach():
    text = builtin_task_text("wipe-laboratory")
    last = text.rindex("position = [")
    bad = text[:last] + "position = [2.4, 0.0, -0.48]" + text[text.index("]", last) + 1:]
    with pytest.raises(InputError, match=r"waypoint\]\] \d+ position \[2.4, 0.0, -0.48\] lies "
                                         r"2.448 m from the base in the xz plane, beyond the "
                                         r"laboratory arm's reach"):
        parse_task(bad, "far.toml")
    sim = builtin_text("thesis-5.2-slide")
    sim = sim.replace("value = [0.32426, 0.39497]", "value = [1.5, 0.39497]")
    with pytest.raises(InputError, match=r"\[\[reference.step\]\] 2 value .* beyond the "
                                         r"simulation arm's reach"):
        parse_scenario(sim, "far.toml")


def _plane_log(path, point, normal=(0, 0, 1)):
    sc = PlaneContactScenario(normal=normal, tangent=(1, 0, 0), surface_point=point,
                              stiffness=2e4, damping=20.0, contact_start=1.0, contact_end=3.0,
                              duration=4.0, force_noise=0.03, position_noise=1e-5)
    t, pos, force = sc.log_arrays()
    write_log(DemonstrationLog(t, pos, force), path)
    return path


def test_plan_and_replay_apply_the_same_reach_check(tmp_path, capsys):
    log = _plane_log(tmp_path / "far.csv", (2.4, 0.0, -0.3))
    for cmd in (["plan", log, "--out", tmp_path / "p"],
                ["replay", log, "--scenario", "wipe-laboratory", "--out", tmp_path / "r"]):
        assert _run(cmd) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "beyond the laboratory arm's reach" in err, err
        assert "setpoints are out of reach" in err
    assert not (tmp_path / "p").exists() and not (tmp_path / "r").exists()


def test_replay_far_from_the_scenario_surface_is_loud(tmp_path, capsys):
    # wipe-laboratory's floor is at z = -0.4566; this log's contact is 0.43 m above it
    log = _plane_log(tmp_path / "high.csv", (0.3, 0.0, -0.0233))
    out = tmp_path / "out"
    assert _run(["replay", log, "--scenario", "wipe-laboratory", "--out", out]) == 0
    err = capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    w = summary["warnings"]
    assert any("lies 0.433 m above the scenario's surface" in x for x in w), w
    assert any(x.startswith("nominal surface: the replay never touched") for x in w), w
    for line in w:
        assert f"impedance-pbd: warning: {line}" in err
    for ev in summary["replays"].values():
        assert ev["contact_gained"] is None
        assert ev.get("predicted_force") in (None,) and ev.get("prediction_error") is None


def test_surface_and_prediction_cross_checks_on_their_own():
    contacts = [{"start": 1.0, "end": 3.0, "normal": np.array([0.0, 0.0, 1.0]),
                 "surface_point": np.array([0.3, 0.0, -0.45])}]
    assert surface_cross_check(contacts, np.array([0.0, 0.0, -0.452]), np.array([0, 0, 1.0])) == []
    w = surface_cross_check(contacts, np.array([0.0, 0.0, -0.5]), np.array([0, 0, 1.0]))
    assert len(w) == 1 and "0.05 m above" in w[0]
    tilted = np.array([np.sin(np.radians(20)), 0, np.cos(np.radians(20))])
    w = surface_cross_check(contacts, np.array([0.3, 0.0, -0.45]), tilted)
    assert len(w) == 1 and "20 deg" in w[0]

    plan = SimpleNamespace(phase=np.array([0, 1, 1, 0]), contacts=contacts)

    def outcome(name, gained, predicted, mean=5.0):
        ev = SimpleNamespace(contact_gained=gained, mean_force_replay=mean)
        from dataclasses import make_dataclass
        R = make_dataclass("R", ["perturbation", "evaluation", "predicted_force"])
        return R(SimpleNamespace(name=name), ev, predicted)

    reps = [outcome("nominal", 1.2, 7.9), outcome("far", float("nan"), 0.0),
            outcome("shallow", 1.5, 0.0), outcome("tilted", 1.3, None)]
    out, w = replay_cross_checks(plan, reps)
    assert [r.predicted_force for r in out] == [7.9, None, None, None]
    assert any(x.startswith("far surface: the replay never touched") for x in w)
    assert any(x.startswith("far surface: the (6.7) force prediction (0 N) is meaningless") for x
               in w)
    assert any(x.startswith("shallow surface: the (6.7)") and "do not reach into" in x for x in w)
    assert not any(x.startswith(("nominal", "tilted")) for x in w)
