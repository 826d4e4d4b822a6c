"""End-to-end: demonstrate, identify, design, replay, evaluate (issue: the demo pipeline).

The outcomes are checked against physics, not against the code's own output:
the identified surface against the scenario's plane, the replayed force against
the demonstrated one, the lowered-surface force against (6.7)/(6.8).
"""

import json

import numpy as np
import pytest

from impedance_pbd import InputError
from impedance_pbd.cli import main
from impedance_pbd.control import apparent_stiffness
from impedance_pbd.pipeline import (
    builtin_task_text,
    load_task,
    parse_task,
    read_plan_csv,
    read_plan_json,
    run_task,
    summarize,
)
from impedance_pbd.pipeline._build import task_environment

TASKS = ("wipe-laboratory", "wipe-simulation")


@pytest.fixture(scope="module", params=TASKS)
def result(request):
    return run_task(load_task(request.param))


def _replay(result, name):
    return next(r for r in result.replays if r.perturbation.name == name)


def test_identified_surface_within_1mm_and_normal_within_1deg(result):
    env = task_environment(result.task)
    n_true = env.plane.normal / np.linalg.norm(env.plane.normal)
    main = max(result.identification.contact_segments, key=lambda s: s.end_time - s.start_time)
    assert abs(float((main.surface_point - env.plane.point) @ n_true)) < 1e-3
    assert np.degrees(np.arccos(min(1.0, float(main.normal @ n_true)))) < 1.0
    # apparent stiffness: the surface in series with the virtual finger (docs/theory.md §2.2)
    expected = apparent_stiffness(env.law.stiffness, result.task.identification.kv)
    assert main.apparent_stiffness == pytest.approx(expected, rel=0.03)


def test_constrained_phase_matches_true_contact(result):
    c = result.plan.contacts
    spans = max(c, key=lambda s: s["end"] - s["start"])
    t_on, t_off = result.demonstration.contact
    # the plan's constrained phase covers the sustained contact of the demonstration
    assert spans["start"] <= t_on + 0.8
    assert abs(spans["end"] - t_off) < 0.1


def test_nominal_replay_force_within_10_percent_and_no_bouncing(result):
    ev = _replay(result, "nominal").evaluation
    assert ev.mean_force_replay == pytest.approx(ev.mean_force_demo, rel=0.10)
    assert ev.contact_losses == 0


def test_lowered_surface_keeps_contact_and_matches_6_8(result):
    nom = _replay(result, "nominal")
    low = _replay(result, "lowered")
    assert low.evaluation.contact_losses == 0
    assert low.evaluation.mean_force_replay > result.task.replay.transition.force_high
    # (6.7): the force drops by k_E k_f / (k_E + k_f) times the 2 cm the surface moved
    k_app = apparent_stiffness(low.environment.law.stiffness, result.task.design.k_f)
    drop = nom.evaluation.mean_force_replay - low.evaluation.mean_force_replay
    assert drop == pytest.approx(k_app * 0.02, rel=0.15)
    assert low.evaluation.mean_force_replay == pytest.approx(low.predicted_force, rel=0.1)


def test_plan_round_trips_through_its_files(result, tmp_path):
    result.plan.write(tmp_path)
    for p in (read_plan_json(tmp_path / "plan.json"),
              read_plan_csv(tmp_path / "plan.csv", tmp_path / "plan.json")):
        np.testing.assert_array_equal(p.setpoint, result.plan.setpoint)
        np.testing.assert_array_equal(p.stiffness, result.plan.stiffness)
        np.testing.assert_array_equal(p.phase, result.plan.phase)


def test_constrained_stiffness_follows_the_design(result):
    plan = result.plan
    n = np.asarray(plan.contacts[-1]["normal"])
    k = plan.stiffness[plan.phase == 1][len(plan.t) // 50]
    # F.3: k_f along the normal, k_p across it
    assert float(n @ k @ n) == pytest.approx(result.task.design.k_f, rel=1e-9)
    t = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    assert float(t @ k @ t) == pytest.approx(result.task.design.k_p, rel=1e-9)


def test_same_task_same_summary_bit_for_bit():
    a = summarize(run_task(load_task("wipe-laboratory")))
    b = summarize(run_task(load_task("wipe-laboratory")))
    a.pop("timings_s")
    b.pop("timings_s")
    from impedance_pbd._io import to_jsonable

    assert json.dumps(to_jsonable(a), sort_keys=True) == json.dumps(to_jsonable(b),
                                                                    sort_keys=True)


def test_torque_limit_warning():
    text = builtin_task_text("wipe-laboratory").replace("torque_limit = 18.0",
                                                        "torque_limit = 2.0")
    res = run_task(parse_task(text, "low-torque.toml"))
    assert any("torque limit" in w for w in res.warnings)


def test_task_file_errors_name_the_key(tmp_path):
    text = builtin_task_text("wipe-laboratory")
    with pytest.raises(InputError, match=r"\[design\] unknown key 'kf'"):
        parse_task(text.replace("k_f = 150.0", "kf = 150.0"), "t.toml")
    with pytest.raises(InputError, match=r"\[environment\] stiffness"):
        parse_task(text.replace("stiffness = 5.0e4", "stiffness = -5.0e4"), "t.toml")
    with pytest.raises(InputError, match="no such task"):
        load_task(tmp_path / "missing.toml")


def test_demo_cli_writes_report_and_summary(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    for f in ("report.html", "summary.json", "plan.csv", "plan.json", "demonstration.csv",
              "identification.json"):
        assert (out / f).is_file(), f
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 10  # self-contained figures
    s = json.loads((out / "summary.json").read_text())
    assert set(s["replays"]) == {"nominal", "lowered", "stiffer", "softer", "tilted"}
    assert "done" in capsys.readouterr().out


def test_plan_cli_rejects_a_log_without_contact(tmp_path, capsys):
    t = np.arange(3000) * 1e-3
    rows = np.column_stack([t, 0.3 + 0.01 * np.sin(t), np.zeros_like(t), -0.4 + 0 * t,
                            np.zeros((t.size, 3))])
    log = tmp_path / "free.csv"
    np.savetxt(log, rows, delimiter=",", header="t,x,y,z,fx,fy,fz", comments="")
    out = tmp_path / "out"
    assert main(["plan", str(log), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no constrained phase" in err[0]
    assert not out.exists()


def test_demo_cli_bad_scenario_exits_2(tmp_path, capsys):
    assert main(["demo", "--scenario", "no-such-task", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no-such-task" in err[0]


def test_plan_and_replay_cli_on_a_recorded_log(tmp_path):
    res = run_task(load_task("wipe-laboratory"))
    from impedance_pbd.logs import write_log

    log = tmp_path / "demo.csv.gz"
    write_log(res.log, log)
    assert main(["plan", str(log), "--out", str(tmp_path / "plan")]) == 0
    p = read_plan_json(tmp_path / "plan" / "plan.json")
    np.testing.assert_allclose(p.setpoint, res.plan.setpoint, atol=1e-12)
    assert main(["replay", str(log), "--scenario", "wipe-laboratory",
                 "--out", str(tmp_path / "rep")]) == 0
    s = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert s["replays"]["nominal"]["contact_losses"] == 0


def test_scenarios_lists_and_shows_tasks(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "wipe-laboratory" in out and "thesis-5.2-press" in out
    assert main(["scenarios", "show", "wipe-laboratory"]) == 0
    text = capsys.readouterr().out
    assert parse_task(text, "shown.toml").name == "wipe-laboratory"


def test_demonstration_sensor_chain(result):
    # appendix D.1: the F/T sensor sees the reaction plus the 0.95 N tool weight in its own
    # frame; after the compensation chain the log holds the contact force, up to the noise
    demo = result.demonstration
    err = demo.log.force - demo.sim.force
    assert np.all(np.abs(err.mean(axis=0)) < 0.01)
    np.testing.assert_allclose(err.std(axis=0), result.task.sensors.force_noise, rtol=0.1)
    # positions are Lambda(theta) of quantised encoders: within a few counts of the truth
    res = 2 * np.pi / (2000 * 212.67)
    th = np.column_stack([demo.log.extra["theta1"], demo.log.extra["theta2"]])
    assert np.max(np.abs(th - demo.sim.theta)) <= res
    # (6.2) velocity with n = 10 of the quantised encoder signal
    k = 5000
    v = (th[k] - th[k - 10]) / (10 * 1e-3)
    np.testing.assert_allclose([demo.log.extra["thetad1"][k], demo.log.extra["thetad2"][k]], v)


@pytest.mark.parametrize("seed", [2, 7, 13])
def test_other_demonstrations_of_the_laboratory_task(seed):
    # a different human (hand-path seed): the surface is still found within 1 mm, and
    # the replays on the nominal and the lowered surface keep contact without bouncing
    import re

    text = re.sub(r"seed = \d+\n", f"seed = {seed}\n", builtin_task_text("wipe-laboratory"),
                  count=1)
    res = run_task(parse_task(text, f"seed{seed}.toml"))
    env = task_environment(res.task)
    main = max(res.identification.contact_segments, key=lambda s: s.end_time - s.start_time)
    assert abs(float((main.surface_point - env.plane.point) @ env.plane.normal)) < 1e-3
    for name in ("nominal", "lowered"):
        assert _replay(res, name).evaluation.contact_losses == 0
