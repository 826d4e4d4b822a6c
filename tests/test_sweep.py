"""Robustness sweeps (issue 13): grid parsing, Latin hypercube, execution on a real Dask
LocalCluster against the single-process result, failed points, resume, summary, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from impedance_pbd.errors import InputError
from impedance_pbd.pipeline import load_task
from impedance_pbd.pipeline._sweep import (
    GAIN_VARIABLES,
    PERTURBATION_VARIABLES,
    Criteria,
    SweepAxis,
    SweepResult,
    SweepSpec,
    lhs_points,
    parse_axes,
    run_sweep,
    summarize_sweep,
)


@pytest.fixture(scope="module")
def lab():
    from impedance_pbd.pipeline._demonstrate import demonstrate

    task = load_task("wipe-laboratory")
    return task, demonstrate(task).log


# tilt 60 deg is outside the environment model's range: those points must fail and be kept
SPEC = SweepSpec(grid=tuple(parse_axes("offset=-0.02:0.0:2,tilt=0:60:2", "--grid",
                                       PERTURBATION_VARIABLES)))


def _canon(rows):
    return json.dumps(rows, sort_keys=True)


def test_parse_axes():
    a = parse_axes(["offset=-0.03:0.01:9,stiffness=1e3:1e6:4:log", "tilt=5"], "--grid",
                   PERTURBATION_VARIABLES)
    assert [x.name for x in a] == ["offset", "stiffness", "tilt"]
    np.testing.assert_allclose(a[0].values, np.linspace(-0.03, 0.01, 9))
    np.testing.assert_allclose(a[1].values, [1e3, 1e4, 1e5, 1e6])
    assert a[1].log and a[2].values == (5.0,)
    g = parse_axes("damping=10:30:3,kf=100", "--gains", GAIN_VARIABLES)
    assert [x.name for x in g] == ["damping_normal", "k_f"]
    for bad in ("speed=1:2:3", "offset=1:2", "offset=a:1:3", "offset=0:1:0",
                "stiffness=-1:10:3:log", "offset=0:1:3,offset=1", "offset=0:1:3:lin",
                "stiffness=1e3,stiffness_scale=2"):
        with pytest.raises(InputError, match="--grid"):
            parse_axes(bad, "--grid", PERTURBATION_VARIABLES)


def test_latin_hypercube_has_one_point_per_stratum():
    axes = (SweepAxis("offset", (-0.03, 0.01)), SweepAxis("stiffness", (1e3, 1e6), log=True))
    pts = lhs_points(axes, 20, seed=3)
    assert pts == lhs_points(axes, 20, seed=3) and pts != lhs_points(axes, 20, seed=4)
    u = (np.array([p["offset"] for p in pts]) + 0.03) / 0.04
    v = (np.log10([p["stiffness"] for p in pts]) - 3.0) / 3.0
    for w in (u, v):
        assert sorted(np.floor(w * 20).astype(int)) == list(range(20))


def test_dask_cluster_gives_the_single_process_result_bit_for_bit(lab, tmp_path):
    distributed = pytest.importorskip("distributed")
    task, log = lab
    serial = run_sweep(task, "log", log, SPEC, workers=1)
    assert len(serial.rows) == 4
    failed = [r for r in serial.rows if r["error"]]
    assert [r["tilt"] for r in failed] == [60.0, 60.0]
    assert all(math.isnan(r["impact_peak"]) for r in failed)
    ok = [r for r in serial.rows if not r["error"]]
    assert all(r["impact_peak"] > 2.5 and r["contact_gained"] > 0 for r in ok)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        dask = run_sweep(task, "log", log, SPEC, client=client)
    assert dask.workers == 2
    assert _canon(dask.rows) == _canon(serial.rows)


def test_resume_recomputes_only_unfinished_points(lab, tmp_path):
    task, log = lab
    spec = SweepSpec(grid=tuple(parse_axes("offset=-0.02:0.0:3", "--grid",
                                           PERTURBATION_VARIABLES)))
    ck = tmp_path / "ck.jsonl"
    full = run_sweep(task, "log", log, spec, workers=1, checkpoint=ck)
    lines = ck.read_text().splitlines()
    assert len(lines) == 1 + 3  # header + one chunk per point (3 points, 1 worker)
    # an interruption: the last chunk lost, the one before cut in half
    ck.write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])
    again = run_sweep(task, "log", log, spec, workers=1, checkpoint=ck, resume=True)
    assert again.computed == 2
    assert _canon(again.rows) == _canon(full.rows)
    other = SweepSpec(grid=tuple(parse_axes("offset=-0.01", "--grid", PERTURBATION_VARIABLES)))
    with pytest.raises(InputError, match="another sweep"):
        run_sweep(task, "log", log, other, workers=1, checkpoint=ck, resume=True)


def _row(point, gs, f_low, offset, holds):
    return {"point": point, "seed": -1, "gain_setting": gs, "f_low": f_low, "offset": offset,
            "force_error_relative": 0.1 if holds else 0.5, "impact_peak": 10.0,
            "contact_losses": 0.0, "position_error_steady": 1e-3, "contact_gained": 2.0,
            "error": None}


def test_summary_region_and_what_to_change():
    task = load_task("wipe-laboratory")
    grid = (SweepAxis("offset", (-0.02, -0.01, 0.0, 0.01)),)
    gains = (SweepAxis("f_low", (0.3, 0.5, 0.7)),)
    holds = {0.3: [False, True, True, True], 0.5: [False, False, True, True],
             0.7: [False, False, True, False]}
    rows = []
    for gi, fl in enumerate((0.3, 0.5, 0.7)):
        for off, h in zip(grid[0].values, holds[fl], strict=True):
            rows.append(_row(len(rows), gi, fl, off, h))
    res = SweepResult(rows=rows, spec=SweepSpec(grid=grid, gains=gains), variables=["offset"],
                      gain_names=["f_low"], nominal={"offset": 0.0, "f_low": 0.5}, task=task,
                      source="x")
    s = summarize_sweep(res, Criteria())
    assert s["region"]["holds_fraction"] == 0.5
    assert s["region"]["variables"]["offset"]["through_nominal"] == [0.0, 0.01]
    assert s["region"]["variables"]["offset"]["holding_range"] == [0.0, 0.01]
    assert s["what_to_change"].startswith("lower f_low from 0.5 N to 0.3 N")
    assert "75 %" in s["what_to_change"] and "50 %" in s["what_to_change"]
    # a stricter criterion: nothing holds, and no neighbour is better
    s2 = summarize_sweep(res, Criteria(max_force_error=0.05))
    assert s2["region"]["holds_fraction"] == 0.0
    assert s2["region"]["variables"]["offset"]["through_nominal"] is None
    assert s2["what_to_change"].startswith("keep the gains")


def test_plan_input_rejects_design_gains(lab, tmp_path):
    from impedance_pbd.pipeline import plan_from_log

    task, log = lab
    _, plan = plan_from_log(task, log)
    spec = SweepSpec(gains=tuple(parse_axes("k_f=100:200:2", "--gains", GAIN_VARIABLES)))
    with pytest.raises(InputError, match="give the demonstration log"):
        run_sweep(task, "plan", plan, spec, workers=1)
    # hysteresis gains work on a plan; its reference force comes from the (F.4) offset
    spec = SweepSpec(gains=tuple(parse_axes("f_low=0.3", "--gains", GAIN_VARIABLES)))
    res = run_sweep(task, "plan", plan, spec, workers=1)
    assert sorted(r["f_low"] for r in res.rows) == [0.3, 0.5]
    for r in res.rows:
        assert r["error"] is None and 5.0 < r["mean_force_demo"] < 12.0


def test_cli_sweep_writes_outputs_and_rejects_bad_input(lab, tmp_path, capsys):
    import pyarrow.parquet as pq

    from impedance_pbd.cli import main
    from impedance_pbd.logs import write_log

    task, log = lab
    src = write_log(log, tmp_path / "demo.csv")
    out = tmp_path / "out"
    assert main(["sweep", str(src), "--scenario", "wipe-laboratory", "--out", str(out),
                 "--grid", "offset=-0.01:0.0:2", "--workers", "1"]) == 0
    assert {p.name for p in out.iterdir()} == {"sweep.parquet", "sweep.json", "sweep.html",
                                               "figures"}
    assert not (tmp_path / "out.sweep-checkpoint.jsonl").exists()
    tbl = pq.read_table(out / "sweep.parquet").to_pydict()
    assert tbl["offset"] == [-0.01, 0.0] and len(tbl["holds"]) == 2
    s = json.loads((out / "sweep.json").read_text())
    assert s["points"] == 2 and s["region"]["variables"]["offset"]["nominal"] == 0.0
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "sweep_contact_losses.png", "sweep_force_error_relative.png", "sweep_impact_peak.png"]
    before = sorted(p.name for p in out.rglob("*"))
    capsys.readouterr()
    assert main(["sweep", str(src), "--scenario", "wipe-laboratory", "--out", str(out),
                 "--grid", "offset=0:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--grid offset=0:1" in err[0]
    assert sorted(p.name for p in out.rglob("*")) == before


def test_heatmap_marks_the_nominal_point(lab):
    from matplotlib.figure import Figure

    from impedance_pbd.report._sweep_figures import plot_sweep_heatmaps

    task = load_task("wipe-laboratory")
    grid = (SweepAxis("offset", (-0.01, 0.0)), SweepAxis("tilt", (0.0, 5.0)))
    rows = [_row(i, 0, 0.5, off, True) | {"tilt": tl}
            for i, (off, tl) in enumerate([(-0.01, 0.0), (-0.01, 5.0), (0.0, 0.0), (0.0, 5.0)])]
    res = SweepResult(rows=rows, spec=SweepSpec(grid=grid), variables=["offset", "tilt"],
                      gain_names=[], nominal={"offset": 0.0, "tilt": 0.0}, task=task,
                      source="x")
    fig = plot_sweep_heatmaps(res, "impact_peak")
    assert isinstance(fig, Figure)
    star = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "*"]
    assert len(star) == 1 and list(star[0].get_xdata()) == [0.0]
