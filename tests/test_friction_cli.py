"""The friction compensation from the command line (issue 14, "the plan uses it").

``plan``, ``replay`` and ``demo --friction-compensation``: the plan's setpoints
lead by the identified drag; ``summary.json`` reports the nominal replay's
tangential and normal force errors with and without it.  Truth: the
simulator's Coulomb friction of ``wipe-laboratory`` (mu = 0.2) and the
tangential lag it causes, ``mu f_n / k_p``; a contact that does not slide has
no friction to compensate (exit 2, one line).
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import asdict
from importlib.resources import files

import numpy as np
import pytest

from impedance_pbd.cli import main
from impedance_pbd.logs import read_log
from impedance_pbd.pipeline import demonstrate, load_task, plan_from_log, replay_task
from impedance_pbd.pipeline._plan import read_plan_json

MU_TOL = 0.02


@functools.cache
def _wipe_log_text() -> tuple[str, str]:
    """The wipe task without its perturbed surfaces (TOML) and its demonstration (CSV)."""
    from impedance_pbd.logs import write_log

    toml = (files("impedance_pbd.pipeline") / "tasks" / "wipe-laboratory.toml").read_text()
    toml = re.split(r"\n\[\[perturbation\]\]", toml)[0] + "\n"
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        scen = Path(d) / "wipe.toml"
        scen.write_text(toml)
        log = demonstrate(load_task(str(scen))).log
        write_log(log, Path(d) / "demo.csv")
        return toml, (Path(d) / "demo.csv").read_text()


@pytest.fixture
def wipe(tmp_path):
    toml, csv = _wipe_log_text()
    (tmp_path / "wipe.toml").write_text(toml)
    (tmp_path / "demo.csv").write_text(csv)
    return tmp_path / "wipe.toml", tmp_path / "demo.csv"


def _pressing_log(path) -> None:
    """Press 3 mm into a 3000 N/m surface with a small normal oscillation, no sliding."""
    ts = 1e-3
    t = np.arange(0.0, 5.0, ts)
    depth = np.interp(t, [0, 1, 1.5, 4, 4.5, 5], [-0.01, 0, 0.003, 0.003, 0, -0.01])
    hold = (t > 1.5) & (t < 4)
    depth += np.where(hold, 0.0007 * np.sin(2 * np.pi * 1.3 * (t - 1.5))
                      + 0.0003 * np.sin(2 * np.pi * 4.1 * (t - 1.5)), 0.0)
    fz = np.where(depth > 0, -3000.0 * depth, 0.0)  # on the environment, into the table
    rows = np.column_stack([t, np.full_like(t, 0.26), np.full_like(t, -0.35),
                            -0.4566 - depth, np.zeros_like(t), np.zeros_like(t), fz])
    np.savetxt(path, rows, delimiter=",", header="t,x,y,z,fx,fy,fz", comments="")


def test_plan_friction_compensation_needs_a_sliding_contact(tmp_path, capsys):
    log = tmp_path / "press.csv"
    _pressing_log(log)
    assert main(["plan", str(log), "--out", str(tmp_path / "plain")]) == 0
    capsys.readouterr()
    out = tmp_path / "out"
    assert main(["plan", str(log), "--out", str(out), "--friction-compensation"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "press.csv" in err[0] and "slides" in err[0]
    assert not out.exists()


def test_demo_friction_compensation_on_a_task_that_does_not_slide(tmp_path, capsys):
    toml, _ = _wipe_log_text()
    a = toml.index("[[demonstration.waypoint]]    # wipe back and forth")
    b = toml.index("[[demonstration.waypoint]]    # lift off")
    press = (toml[:a] + "[[demonstration.waypoint]]\nposition = [0.26, 0.0, -0.4833]\n"
             "duration = 2.0\n" + toml[b:]).replace("tremor = 2.0e-4", "tremor = 0.0")
    scen = tmp_path / "press.toml"
    scen.write_text(press)
    out = tmp_path / "demo"
    assert main(["demo", "--scenario", str(scen), "--out", str(out), "--no-interactive",
                 "--friction-compensation"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not" in err[0] and "slides" in err[0]
    assert not out.exists()


def test_replay_friction_compensation_with_a_shift_needs_a_sliding_contact(tmp_path, capsys):
    # the generalised replay designs the friction-compensated plan: nothing to compensate
    log = tmp_path / "press.csv"
    _pressing_log(log)
    out = tmp_path / "rep"
    assert main(["replay", str(log), "--scenario", "wipe-laboratory", "--out", str(out),
                 "--friction-compensation", "--shift", "0.01,0,0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "press.csv" in err[0] and "slides" in err[0]
    assert not out.exists()


def test_plan_and_replay_with_friction_compensation(wipe, tmp_path, monkeypatch):
    # report.html is not under test here (and its figures take most of the time)
    import impedance_pbd.report._pipeline_figures as figures

    monkeypatch.setattr(figures, "write_pipeline_report", lambda *a, **k: None)
    scen, log = wipe
    task = load_task(str(scen))
    demo = read_log(log)
    _, p0 = plan_from_log(task, demo)  # the default plan
    assert main(["plan", str(log), "--scenario", str(scen), "--out", str(tmp_path / "p1"),
                 "--friction-compensation"]) == 0
    p1 = read_plan_json(tmp_path / "p1" / "plan.json")
    lead = p1.setpoint - p0.setpoint
    # along the surface about the drag over k_p, mu f_n / k_p = 0.2 x 8 N / 2000 N/m = 0.8 mm
    big = float(np.max(np.abs(lead[:, 0])))
    assert 0.5e-3 < big < 2.0 * task.environment.friction * 12.0 / task.design.k_p
    # along the normal the drag across the controlled plane (y) through the arm: at most
    # a friction force over k_f (0.2 x 12 N / 150 N/m = 16 mm), and present
    dz = float(np.max(np.abs(lead[:, 2])))
    assert 1e-4 < dz < task.environment.friction * 12.0 / task.design.k_f
    assert main(["replay", str(log), "--scenario", str(scen), "--out", str(tmp_path / "r"),
                 "--friction-compensation"]) == 0
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    fc = s["friction_compensation"]
    assert abs(fc["mu"][0] - task.environment.friction) <= MU_TOL
    unc, comp = fc["uncompensated"], fc["compensated"]
    # the plain replay's error is the nominal replay's of 'replay' without the option
    assert comp["position_error"] == s["replays"]["nominal"]["position_error"]
    lag = task.environment.friction * 8.0 / task.design.k_p
    assert unc["position_error"]["steady"] > 0.5 * lag
    assert comp["position_error"]["steady"] < 0.6 * unc["position_error"]["steady"]
    # the drag across the plane loaded the normal force; compensated, it no longer does
    assert comp["force_error"]["steady"] < 0.5 * unc["force_error"]["steady"]
    assert comp["contact_losses"] == 0
    # the uncompensated figures are those of the default plan's replay
    ev = replay_task(task, p0, demo)[0][0].evaluation
    assert unc["position_error"] == pytest.approx(asdict(ev.position_error), rel=1e-12)
    assert unc["force_error"] == pytest.approx(asdict(ev.force_error), rel=1e-12)
