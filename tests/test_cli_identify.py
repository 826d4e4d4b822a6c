"""``impedance-pbd identify``: outputs on success; exit 2, one line, no output on bad input."""

import csv
import json

import numpy as np
import pytest

from impedance_pbd.cli import main
from impedance_pbd.logs import DemonstrationLog, write_log
from impedance_pbd.perception import PlaneContactScenario

HEADER = "t,x,y,z,fx,fy,fz\n"


@pytest.fixture(scope="module")
def demo_csv(tmp_path_factory):
    # pressing and wiping on a floor (outward normal +z), thesis experiment axes x, z
    sc = PlaneContactScenario(normal=(0, 0, 1), tangent=(1, 0, 0), surface_point=(0.4, 0.1, -0.45),
                              stiffness=2e4, damping=20.0, contact_start=1.0, contact_end=3.0,
                              duration=4.0, force_noise=0.03, position_noise=1e-5)
    t, pos, force = sc.log_arrays()
    path = tmp_path_factory.mktemp("logs") / "demo.csv"
    write_log(DemonstrationLog(t, pos, force), path)
    return path


def _run(argv):
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors
        return exc.code


def test_identify_writes_json_csv_and_figures(demo_csv, tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(["identify", demo_csv, "--out", out, "--decimate", "10"]) == 0
    stdout = capsys.readouterr().out
    assert "found 2 discontinuities" in stdout and "wrote" in stdout
    ident = json.loads((out / "identification.json").read_text())
    assert ident["axes"] == "xz"
    p = ident["parameters"]
    assert (p["K_v"], p["B_v"], p["X_H"], p["T_H"], p["A"], p["U"]) == (700, 10, 0.02, 1, 0.5, 0.1)
    assert (p["k_f"], p["k_p"], p["detector"], p["force_threshold"]) == (200, 2000, "threshold",
                                                                         0.5)
    assert [d["kind"] for d in ident["discontinuities"]] == ["contact", "release"]
    for d in ident["discontinuities"]:
        assert set(d) == {"kind", "onset_index", "onset_time", "detection_index",
                          "detection_time", "provisional"}
    segs = ident["segments"]
    assert [s["in_contact"] for s in segs] == [False, True, False]
    c = segs[1]
    for key in ("c", "K", "B", "M", "sigma_c", "sigma_K", "sigma_B", "sigma_M"):
        assert key in c["batch"]
    assert c["normal"] == pytest.approx([0, 0, 1], abs=0.01)
    assert c["surface_point"][2] == pytest.approx(-0.45, abs=1e-3)
    # series stiffness 2e4*700/20700 = 676.3 N/m; environment back to ~2e4
    assert c["apparent_stiffness"] == pytest.approx(2e4 * 700 / 20700, rel=0.02)
    assert c["environment_stiffness_uncertainty"] is None or c[
        "environment_stiffness_uncertainty"] > 0
    assert np.allclose(c["stiffness_design"], np.diag([2000, 2000, 200]), atol=5)
    with open(out / "recursive.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["t", "k", "c_x", "c_z"]
    assert {"sigma_K_zz", "e", "du", "speed", "phi_hat_z"} <= set(rows[0])
    assert len(rows) - 1 == len(range(0, 4000, 10))
    for png in ("bias", "stiffness", "damping", "mass", "output", "speed", "force"):
        assert (out / f"{png}.png").read_bytes()[:4] == b"\x89PNG"


def test_identify_options_reach_the_estimator(demo_csv, tmp_path):
    out = tmp_path / "o2"
    rc = _run(["identify", demo_csv, "--out", out, "--axes", "z", "--detector", "model",
               "--kv", "800", "--bv", "12", "--xh", "0.03", "--th", "2", "--a", "0.4", "--u",
               "0.2", "--kf", "150", "--kp", "3000", "--no-figures"])
    assert rc == 0
    p = json.loads((out / "identification.json").read_text())["parameters"]
    assert (p["axes"], p["detector"], p["K_v"], p["B_v"], p["X_H"], p["T_H"]) == (
        "z", "model", 800, 12, 0.03, 2)
    assert (p["A"], p["U"], p["k_f"], p["k_p"]) == (0.4, 0.2, 150, 3000)
    assert sorted(x.name for x in out.iterdir()) == ["identification.json", "recursive.csv"]


def _bad_logs(tmp_path):
    rows = "".join(f"{k * 1e-3},0.4,0.1,-0.4,0,0,-1\n" for k in range(30))
    files = {
        "missing.csv": "t,x,y,z,fx,fy\n0,0,0,0,0,0\n0.001,0,0,0,0,0\n",
        "nan.csv": HEADER + rows + "0.03,0.4,nan,-0.4,0,0,-1\n",
        "inf.csv": HEADER + rows + "0.03,0.4,0.1,-0.4,inf,0,-1\n",
        "decreasing.csv": HEADER + rows + "0.0285,0.4,0.1,-0.4,0,0,-1\n",
        "irregular.csv": HEADER + rows + "0.0405,0.4,0.1,-0.4,0,0,-1\n",  # a dropout
        "short.csv": HEADER + "".join(f"{k * 1e-3},0,0,0,0,0,0\n" for k in range(5)),
        "empty.csv": "",
        "garbage.parquet": "this is not parquet",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return list(files)


def test_bad_logs_exit_2_with_one_line_and_write_nothing(tmp_path, capsys):
    for name in _bad_logs(tmp_path) + ["does-not-exist.csv"]:
        out = tmp_path / f"out-{name}"
        assert _run(["identify", tmp_path / name, "--out", out]) == 2, name
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        assert name in err, err
        assert not out.exists(), name


def test_bad_options_exit_2_naming_the_option(demo_csv, tmp_path, capsys):
    for opt, val in [("--kv", "-700"), ("--bv", "0"), ("--xh", "nan"), ("--th", "-1"),
                     ("--a", "0"), ("--u", "abc"), ("--kf", "-1"), ("--kp", "0"),
                     ("--force-threshold", "-0.5"), ("--decimate", "0"), ("--axes", "xw"),
                     ("--noise-floor", "0.6")]:  # must lie below the 0.5 N threshold
        out = tmp_path / f"out{opt}"
        assert _run(["identify", demo_csv, "--out", out, opt, val]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and opt in err, err
        assert not out.exists()


def test_failure_leaves_an_existing_directory_untouched(tmp_path, capsys):
    _bad_logs(tmp_path)
    out = tmp_path / "existing"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    assert _run(["identify", tmp_path / "nan.csv", "--out", out]) == 2
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "old"
