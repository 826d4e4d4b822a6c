"""Property-based: whatever bytes, CSV-ish text or numeric table a log holds, the reader and
``impedance-pbd identify`` answer with exit 0 or 2, never a traceback, never a NaN or Inf
written for finite input, and leave DIR unchanged on failure (issue 8)."""

import contextlib
import io
import math
import os
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from impedance_pbd.cli import main
from impedance_pbd.errors import InputError, InputWarning
from impedance_pbd.logs import read_log

SETTINGS = settings(max_examples=25, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])
HEADER = "t,x,y,z,fx,fy,fz"


def _snapshot(root):
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = open(p, "rb").read()
    return out


def _identify(path, out):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main(["identify", str(path), "--out", str(out), "--no-figures",
                       "--decimate", "5"])
        except SystemExit as exc:  # argparse only
            rc = exc.code
    return rc, err.getvalue()


def _check(path, out_root):
    """The invariants, on the reader and on the command."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InputWarning)
            log = read_log(path)
        finite = True
        assert np.all(np.isfinite(log.position)) and np.all(np.isfinite(log.force))
    except InputError as exc:
        assert "\n" not in str(exc)
        finite = False
    out = out_root / "out"
    out.mkdir(exist_ok=True)
    (out / "keep.txt").write_text("old")
    before = _snapshot(out)
    rc, err = _identify(path, out)
    assert rc in (0, 2), (rc, err)
    assert "Traceback" not in err
    if rc == 2:
        assert len([ln for ln in err.splitlines() if ln.startswith("impedance-pbd: error")]) == 1
        assert _snapshot(out) == before
    else:
        assert finite
        text = (out / "identification.json").read_text()
        assert "NaN" not in text and "Infinity" not in text
        with open(out / "recursive.csv") as fh:
            next(fh)
            for line in fh:
                for cell in line.rstrip("\n").split(","):
                    assert cell == "" or math.isfinite(float(cell)), cell
    for p in out.iterdir():
        if p.name != "keep.txt":
            (p.unlink() if p.is_file() else None)


@SETTINGS
@given(data=st.binary(max_size=400))
def test_arbitrary_bytes(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("b")
    for name in ("log.csv", "log.csv.gz", "log.parquet"):
        (d / name).write_bytes(data)
        _check(d / name, d)


_cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(repr),
    st.integers(-10**20, 10**20).map(str),
    st.sampled_from(["", " ", "nan", "true", "abc", '"', '"1,2"', "1e999", "0x1", "--1", "\t"]),
    st.text(alphabet=st.characters(codec="utf-8"), max_size=4),
)


@SETTINGS
@given(header=st.sampled_from([HEADER, HEADER + ",x", "t,x,y,z,fx,fy",
                               " t , x , y , z , fx, fy, fz", HEADER + ",note"]),
       rows=st.lists(st.lists(_cell, min_size=5, max_size=9), max_size=12),
       newline=st.sampled_from(["\n", "\r\n"]))
def test_csv_ish_text(tmp_path_factory, header, rows, newline):
    d = tmp_path_factory.mktemp("c")
    text = newline.join([header] + [",".join(r) for r in rows]) + newline
    (d / "log.csv").write_bytes(text.encode("utf-8", errors="surrogatepass"))
    _check(d / "log.csv", d)


@SETTINGS
@given(n=st.integers(2, 400), dt=st.sampled_from([1e-3, 2e-3, 1e-4, 0.5, 2.0, 1e-7]),
       jitter=st.floats(0.0, 0.6), scale=st.sampled_from([1e-3, 1.0, 1e3, 1e8]),
       fscale=st.sampled_from([0.0, 1.0, 30.0, 1e6]), seed=st.integers(0, 2**16),
       fmt=st.sampled_from(["csv", "parquet"]))
def test_numeric_tables(tmp_path_factory, n, dt, jitter, scale, fscale, seed, fmt):
    from impedance_pbd.logs import write_table

    rng = np.random.default_rng(seed)
    t = np.cumsum(dt * (1.0 + jitter * rng.uniform(-1, 1, n)))
    pos = 0.4 + scale * 0.01 * rng.standard_normal((n, 3)).cumsum(0) / np.sqrt(n)
    frc = fscale * np.minimum(0.0, rng.standard_normal((n, 3)))
    cols = {"t": t, "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2],
            "fx": frc[:, 0], "fy": frc[:, 1], "fz": frc[:, 2]}
    d = tmp_path_factory.mktemp("n")
    path = write_table(cols, d / f"log.{fmt}")
    _check(path, d)
