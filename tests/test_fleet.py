"""Fleets of logs (issue 13): identify and plan on several logs or a directory, in parallel
worker processes, one folder per log and a comparison table; a bad log is a row."""

from __future__ import annotations

import csv
import json

import pytest

from impedance_pbd.cli import main
from impedance_pbd.pipeline._fleet import expand_logs, folder_names


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    import re

    from impedance_pbd.logs import write_log
    from impedance_pbd.pipeline import builtin_task_text, parse_task
    from impedance_pbd.pipeline._demonstrate import demonstrate

    d = tmp_path_factory.mktemp("fleet")
    base = builtin_task_text("wipe-laboratory")
    for seed in (1, 5):
        text = re.sub(r"seed = \d+\n", f"seed = {seed}\n", base, count=1)
        write_log(demonstrate(parse_task(text, "x.toml")).log, d / f"demo{seed}.csv")
    return d


def test_expand_and_folder_names(logs, tmp_path):
    found = expand_logs([str(logs), str(logs / "demo1.csv")])
    assert [p.name for p in found] == ["demo1.csv", "demo5.csv"]
    assert folder_names([logs / "a.csv", tmp_path / "a.csv.gz", logs / "b.parquet"]) == [
        "a", "a-2", "b"]


def test_identify_fleet_in_parallel_matches_single_runs(logs, tmp_path):
    out = tmp_path / "fleet"
    bad = tmp_path / "empty.csv"
    bad.write_text("")
    rc = main(["identify", str(logs / "demo1.csv"), str(logs / "demo5.csv"), str(bad),
               "--out", str(out), "--scenario", "wipe-laboratory", "--no-figures",
               "--workers", "2"])
    assert rc == 2  # one log failed: reported, the others written
    rows = list(csv.DictReader(open(out / "fleet.csv", encoding="utf-8")))
    assert [r["folder"] for r in rows] == ["demo1", "demo5", "empty"]
    assert [r["status"] for r in rows] == ["0", "0", "2"]
    assert "empty" in rows[2]["error"] and not (out / "empty").exists()
    for r in rows[:2]:
        assert float(r["normal_z"]) > 0.99 and abs(float(r["surface_z"]) - 0.0) < 0.5
        assert float(r["apparent_stiffness"]) > 0
    # the fleet's folder holds what the single-log command writes, byte for byte
    single = tmp_path / "single"
    assert main(["identify", str(logs / "demo5.csv"), "--out", str(single), "--scenario",
                 "wipe-laboratory", "--no-figures"]) == 0
    for name in ("identification.json", "recursive.csv"):
        assert (out / "demo5" / name).read_bytes() == (single / name).read_bytes()
    data = json.loads((out / "fleet.json").read_text())
    assert [r["log"] for r in data["logs"]] == [str(logs / "demo1.csv"),
                                                str(logs / "demo5.csv"), str(bad)]


def test_plan_fleet_from_a_directory(logs, tmp_path):
    out = tmp_path / "plans"
    assert main(["plan", str(logs), "--out", str(out), "--workers", "1"]) == 0
    for name in ("demo1", "demo5"):
        assert {p.name for p in (out / name).iterdir()} >= {"plan.csv", "plan.json",
                                                             "identification.json"}
    rows = list(csv.DictReader(open(out / "fleet.csv", encoding="utf-8")))
    assert [r["status"] for r in rows] == ["0", "0"] and all(int(r["contacts"]) >= 1
                                                            for r in rows)
