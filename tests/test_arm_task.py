"""The built-in 3-D task wipe-panda end to end, and its checks and CLI errors.

Expected values are physics and the task's known truth: the table's true
height and normal (the simulation's), the demonstrated normal force, the
series-spring force drop (6.7)-(6.8) ``k_E k_f / (k_E + k_f) * 0.02``, the
held reference orientation.
"""

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from impedance_pbd.cli import main  # noqa: E402
from impedance_pbd.errors import InputError  # noqa: E402
from impedance_pbd.pipeline import load_task, parse_task  # noqa: E402
from impedance_pbd.pipeline._arm_task import (  # noqa: E402
    _limit_warnings,
    _torque_warnings,
    run_arm_task,
)
from impedance_pbd.robots import panda  # noqa: E402


@pytest.fixture(scope="module")
def result():
    task = load_task("wipe-panda")
    # the nominal and the lowered table (the other three are the same code path)
    import dataclasses

    task = dataclasses.replace(task, perturbation=task.perturbation[:1])
    return run_arm_task(task)


def test_wipe_panda_meets_the_acceptance_figures(result):
    a = result.summary["acceptance"]
    assert a["surface_error_mm"] < 1.0
    assert a["normal_error_deg"] < 1.0
    assert abs(a["nominal_force_error_percent"]) < 10.0
    # (6.8): the series spring of table (3000 N/m) and k_f (200 N/m) over 2 cm
    assert a["force_drop_predicted_N"] == pytest.approx(3000 * 200 / 3200 * 0.02, rel=1e-12)
    assert abs(a["force_drop_error_percent"]) < 15.0
    assert a["contact_losses"] == 0
    assert a["tangential_error_max_mm"] < 5.0
    assert a["orientation_error_max_deg"] < 2.0
    assert result.summary["warnings"] == []
    # the hand's static press: hand spring (300 N/m) in series with the table (3000 N/m),
    # hand placed F/3000 + F/300 below the table -> F = 10 N at rest; over the 0.5 s hold
    # the arm still rocks on the table (about +-1 N), its mean force is F
    hold = (result.demo.t >= 2.0) & (result.demo.t < 2.5)
    assert result.demo.f_n[hold].mean() == pytest.approx(10.0, rel=0.05)


def test_limit_warnings_name_the_joint():
    arm = panda()
    n = arm.dof
    tau = np.zeros((10, n))
    tau[3:5, 5] = arm.joints.torque_limit[5]
    w = _torque_warnings(arm, tau, "replay x")
    assert len(w) == 1 and arm.joint_names[5] in w[0] and "20 %" in w[0]
    assert _torque_warnings(arm, 0.5 * tau, "replay x") == []
    q = np.tile(arm.home, (4, 1))
    assert _limit_warnings(arm, q, "demo") == []
    q[2, 3] = arm.limits.upper[3] + 0.01
    w = _limit_warnings(arm, q, "demo")
    assert len(w) == 1 and arm.joint_names[3] in w[0]


def test_task_file_errors_are_one_line():
    with pytest.raises(InputError, match="needs an \\[arm\\] table"):
        parse_task('[task]\nname = "a"\nrobot = "urdf"\n', "a.toml")
    with pytest.raises(InputError, match="a.toml: \\[design\\] k_p"):
        parse_task('[task]\nname = "a"\nrobot = "panda"\n[design]\nk_p = -1.0\n', "a.toml")


def test_cli_urdf_errors_exit_2(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["demo", "--scenario", "wipe-panda", "--urdf", str(tmp_path / "no.urdf"),
                 "--ee-frame", "tool0", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--urdf" in err[0]
    assert main(["demo", "--scenario", "wipe-panda", "--ee-frame", "tool0",
                 "--out", str(out)]) == 2
    assert "--urdf and --ee-frame" in capsys.readouterr().err
    assert not out.exists()


def test_summary_is_json(result, tmp_path):
    from impedance_pbd.pipeline._arm_task import write_arm_outputs

    s = write_arm_outputs(result, tmp_path)
    back = json.loads((tmp_path / "summary.json").read_text())
    assert back["acceptance"]["surface_within_1mm"] is True
    assert back["replays"].keys() == s["replays"].keys()
    assert (tmp_path / "report.html").stat().st_size > 10_000
