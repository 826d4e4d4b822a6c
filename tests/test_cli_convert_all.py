"""``convert FILE.h5 --all``: one canonical log per demonstration, atomically (issue 10).

A robomimic-style file (``data/demo_k/obs/...``, positions in mm, a ``mask``
group that is not a demonstration) is converted in one command; each log must
hold the arrays written into it (mm -> m exactly), and a bad demonstration
anywhere leaves the output directory as it was.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from impedance_pbd.cli import main
from impedance_pbd.logs import read_log

h5py = pytest.importorskip("h5py")

COLS = "t=t,position=obs/eef_pos,force=obs/ft_force"


def _demo(n, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 2e-3
    pos_mm = np.column_stack([400 + 50 * np.sin(t), 100 + rng.normal(0, 1e-3, n),
                              -450 + 5 * np.cos(3 * t)])
    f = np.column_stack([np.zeros(n), np.zeros(n), -10 * (t > 0.5)])
    return t, pos_mm, f


def _write(path, demos, bad=None):
    with h5py.File(path, "w") as h:
        for name, (t, pos, f) in demos.items():
            g = h.create_group(f"data/{name}")
            g["t"], g["obs/eef_pos"], g["obs/ft_force"] = t, pos, f
        h.create_group("mask")["train"] = np.arange(3)  # robomimic's split lists
        if bad is not None:
            t, pos, f = demos["demo_0"]
            pos = pos.copy()
            pos[7, 1] = np.nan
            g = h.create_group(f"data/{bad}")
            g["t"], g["obs/eef_pos"], g["obs/ft_force"] = t, pos, f
    return path


@pytest.fixture(scope="module")
def demos():
    return {"demo_0": _demo(600, 0), "demo_1": _demo(900, 1)}


def test_all_demonstrations_converted(tmp_path, demos, capsys):
    src = _write(tmp_path / "robomimic.hdf5", demos)
    out = tmp_path / "logs"
    rc = main(["convert", str(src), "--all", "--out", str(out), "--columns", COLS,
               "--position-unit", "mm", "--format", "parquet"])
    assert rc == 0, capsys.readouterr().err
    assert "group mask skipped" in capsys.readouterr().err  # warned, not silent
    index = json.loads((out / "conversion.json").read_text())
    assert [d["demo"] for d in index["demonstrations"]] == ["data/demo_0", "data/demo_1"]
    assert index["skipped"] == [{"demo": "mask", "missing": ["obs/eef_pos", "obs/ft_force",
                                                             "t"]}]
    for d in index["demonstrations"]:
        t, pos_mm, f = demos[d["demo"].split("/")[-1]]
        log = read_log(out / d["log"])
        assert d["log"].endswith(".parquet") and log.n_samples == t.size == d["samples"]
        assert np.array_equal(log.t, t) and np.array_equal(log.force, f)
        assert np.max(np.abs(log.position - pos_mm * 1e-3)) <= 1e-16 * 500
        rep = json.loads((out / d["report"]).read_text())
        assert rep["demo"] == d["demo"] and rep["units"]["position"] == "mm"


def test_a_bad_demonstration_writes_nothing(tmp_path, demos, capsys):
    src = _write(tmp_path / "bad.h5", demos, bad="demo_2")
    out = tmp_path / "logs"
    out.mkdir()
    (out / "keep.txt").write_text("before")
    rc = main(["convert", str(src), "--all", "--out", str(out), "--columns", COLS,
               "--position-unit", "mm"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "data/demo_2" in err[-1] and "row 7 of position" in err[-1]
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "before"


@pytest.mark.parametrize("argv,needle", [
    (["--demo", "data/demo_0"], "give it or --demo, not both"),
    ([], None),
])
def test_all_bad_options(tmp_path, demos, capsys, argv, needle):
    src = _write(tmp_path / "d.h5", demos)
    if needle is None:  # --all on a table
        src = tmp_path / "d.csv"
        src.write_text("t,x,y,z,fx,fy,fz\n0,0,0,0,0,0,0\n0.001,0,0,0,0,0,0\n")
        needle = "is a table source; --all converts the demonstrations of an HDF5"
    rc = main(["convert", str(src), "--all", "--out", str(tmp_path / "o"), "--columns", COLS,
               *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "o").exists()
