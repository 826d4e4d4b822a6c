"""CLI: reproduce, simulate, scenarios."""

import json

import pytest

from impedance_pbd.cli import main
from impedance_pbd.scenarios import builtin_text
from impedance_pbd.simulation import SimResult


def test_reproduce_writes_result_json_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["reproduce", "thesis-5.2-press", "thesis-5.2-setpoint", "--out", str(out),
                 "--data", "parquet"]) == 0
    res = json.loads((out / "thesis-5.2-press" / "result.json").read_text())
    assert res["passed"] is True
    q = res["quantities"]["exact_equilibrium_error_at_motor"]
    assert q["thesis"] == 9.98595 and q["unit"] == "N"
    for f in ("fig_5_16.png", "fig_5_17.png", "fig_5_18.png", "main.parquet"):
        assert (out / "thesis-5.2-press" / f).stat().st_size > 1000
    assert (out / "thesis-5.2-setpoint" / "fig_5_9.png").exists()
    r = SimResult.from_parquet(out / "thesis-5.2-press" / "main.parquet")
    assert r.metadata["scenario"] == "thesis-5.2-press"
    assert "thesis 9.98595" in capsys.readouterr().out


def test_simulate_a_scenario_file(tmp_path):
    src = tmp_path / "mine.toml"
    src.write_text(builtin_text("thesis-5.2-setpoint").replace("duration = 4.0",
                                                               "duration = 1.0"))
    out = tmp_path / "sim"
    assert main(["simulate", str(src), "--out", str(out), "--format", "csv"]) == 0
    r = SimResult.from_csv(out / "simulation.csv")
    assert r.n_samples == 1001
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == "thesis-5.2-setpoint" and "max_abs_joint_error_rad" in s
    assert (out / "positions.png").exists()


def test_bad_scenario_file_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    src = tmp_path / "bad.toml"
    src.write_text(builtin_text("thesis-5.2-press").replace("stiffness = 1.0e5",
                                                            "stiffness = -1.0e5"))
    out = tmp_path / "sim"
    assert main(["simulate", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "bad.toml: [environment] stiffness" in err
    assert not out.exists()
    src.write_text(builtin_text("thesis-5.2-press").replace("[controller]", "[controller]\n"
                                                                           "gain = 1"))
    assert main(["simulate", str(src), "--out", str(out)]) == 2
    assert "unknown key 'gain'" in capsys.readouterr().err


def test_scenarios_list_and_show(capsys):
    assert main(["scenarios"]) == 0
    listing = capsys.readouterr().out
    assert "thesis-5.2-slide" in listing and "thesis-5.1" in listing
    assert main(["scenarios", "show", "thesis-5.2-slide"]) == 0
    assert capsys.readouterr().out == builtin_text("thesis-5.2-slide")
    assert main(["scenarios", "show", "nope"]) == 2
    assert main(["reproduce", "nope", "--out", "x"]) == 2


@pytest.mark.parametrize("argv", [["simulate", "thesis-5.2-press"], ["reproduce"]])
def test_out_is_required(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
