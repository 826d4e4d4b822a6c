"""Hostile and mistaken logs: named, never echoed, one line; jitter resampled (issues 7, 8)."""

import gzip
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from impedance_pbd.errors import InputError, InputWarning
from impedance_pbd.logs import read_log

H = "t,x,y,z,fx,fy,fz\n"
ROWS = "".join(f"{k * 1e-3},0.4,0.1,-0.4,0,0,-1\n" for k in range(50))


def _rows(n=5, t=1e-3, pos="0.4,0.1,-0.4", f="0,0,-1"):
    return "".join(f"{k * t},{pos},{f}\n" for k in range(n))


CASES = [
    ("dup.csv", "t,x,y,z,fx,fy,fz,x\n" + _rows().replace("\n", ",3\n"),
     r"line 1: column 'x' appears twice in the header \(fields 2 and 8\)"),
    ("short.csv", H + ROWS + "0.05,0.4,0.1\n", r"line 52: expected 7 fields .* got 3"),
    ("long.csv", H + ROWS + "0.05,0.4,0.1,1,1,1,1,1\n", r"line 52: expected 7 fields .* got 8"),
    ("trunc.csv", H + ROWS + "0.05,0.4,0.1,-0.4,0,0", r"line 52: .* got 6 \(a short or trunc"),
    ("utf16.csv", (H + ROWS).encode("utf-16"), r"is UTF-16 text; save it as UTF-8"),
    ("gz.csv", gzip.compress((H + ROWS).encode()), r"is gzip-compressed.*name it \.csv\.gz"),
    ("plain.csv.gz", H + ROWS, r"is not gzip-compressed \(plain text\?\): name it \.csv"),
    ("latin.csv", (H.strip() + ",note\n" + _rows().replace("\n", ",caf\xe9\n")).encode("latin-1"),
     r"line 2, column 28: byte 0xe9 is not UTF-8"),
    ("bin.csv", bytes(range(256)) * 4, r"is binary data"),
    ("ctrl.csv", H + ROWS + "0.05,0.4,0.1,-0.4,0,0,\x01\n", r"line 52, column 23: control byte"),
    ("bool.csv", H + _rows(f="0,0,true"), r"line 2, column 'fz': expected a number, got 'true'"),
    ("date.csv", H + "".join(f"2024-01-01T00:00:0{k},0.4,0.1,-0.4,0,0,-1\n" for k in range(5)),
     r"line 2, column 't': expected a number"),
    ("huge.csv", H + _rows(pos="1e300,0.1,-0.4"), r"line 2, column 'x': \|x\| = 1e\+300 m is "
                                                  r"beyond 100 m"),
    ("mm.csv", H + _rows(pos="400,100,-400"),
     r"beyond 100 m.*millimetres, say so with --position-unit mm"),
    ("force.csv", H + _rows(f="0,0,-1e12"), r"line 2, column 'fz': .* beyond 100000 N"),
    ("slow.csv", H + _rows(t=2.0), r"sample interval is 2 s, beyond 1 s.*milliseconds\?"),
    ("ns.csv", H + _rows(t=1e6),
     r"nanoseconds\? say so with --time-unit ns \(or divide it by 1000000000\)"),
    ("fast.csv", H + _rows(t=1e-9), r"below 1e-06 s"),
    ("gap.csv", H + ROWS + "0.2,0.4,0.1,-0.4,0,0,-1\n", r"line 52, column 't': a gap of 0.151 s"),
    ("quote.csv", H + ROWS + '0.05,"0.4,0.1,-0.4,0,0,-1\n', r"line 52: not valid CSV"),
    ("empty.csv", "", r"the file is empty"),
    ("blank.csv", "\n\n", r"line 1 is empty"),
    ("cell.csv", H + ROWS + "\n\n0.05,0.4,,-0.4,0,0,1\n", r"line 54, column 'y': expected a "
                                                         r"finite number, got an empty cell"),
    ("trunc.csv.gz", gzip.compress((H + ROWS).encode())[:60], r"corrupt or truncated gzip"),
]


@pytest.mark.parametrize("name,data,match", CASES, ids=[c[0] for c in CASES])
def test_hostile_logs_are_one_line_errors_that_never_echo_the_bytes(tmp_path, name, data, match):
    p = tmp_path / name
    (p.write_bytes if isinstance(data, bytes) else p.write_text)(data)
    with pytest.raises(InputError, match=match) as exc:
        read_log(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)) and "\n" not in msg
    assert all(32 <= ord(c) < 127 for c in msg), msg  # nothing binary echoed


def test_parquet_types_and_misnamed_formats(tmp_path):
    base = {c: [0.1] * 3 for c in ("x", "y", "z", "fx", "fy")}
    pq.write_table(pa.table({"t": [0.0, 1e-3, 2e-3], **base, "fz": [True, False, True]}),
                   tmp_path / "b.parquet")
    with pytest.raises(InputError, match="column 'fz' holds booleans"):
        read_log(tmp_path / "b.parquet")
    pq.write_table(pa.table({"t": pa.array([1, 2, 3], pa.timestamp("s")), **base,
                             "fz": [0.0] * 3}), tmp_path / "ts.parquet")
    with pytest.raises(InputError, match=r"column 't' holds timestamp"):
        read_log(tmp_path / "ts.parquet")
    pq.write_table(pa.table({"t": ["0", "0.001", "x"], **base, "fz": [0.0] * 3}),
                   tmp_path / "s.parquet")
    with pytest.raises(InputError, match=r"row 3, column 't': expected a number, got 'x'"):
        read_log(tmp_path / "s.parquet")
    (tmp_path / "p.csv").write_bytes((tmp_path / "b.parquet").read_bytes())
    with pytest.raises(InputError, match=r"is a Parquet file, not CSV text: name it \.parquet"):
        read_log(tmp_path / "p.csv")
    (tmp_path / "g.parquet").write_bytes(gzip.compress(b"t,x\n"))
    with pytest.raises(InputError, match="is not a Parquet file .*gzip"):
        read_log(tmp_path / "g.parquet")


def test_whitespace_in_header_and_cells_is_accepted(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("t, x, y, z, fx, fy, fz\n" + "".join(
        f"{k * 1e-3}, 0.4, 0.1, -0.4, 0, 0, -1\n" for k in range(5)))
    log = read_log(p)
    assert log.n_samples == 5 and log.position[0].tolist() == [0.4, 0.1, -0.4]


@pytest.mark.parametrize("body,match", [
    (H + _rows(pos="40,10,-40"), r"positions reach 57.45 m .* millimetres"),
    (H + _rows(t=1.0),
     r"sample interval is 1 s \(1 Hz\).* milliseconds, say so with --time-unit ms"),
])
def test_unit_mistakes_warn_naming_the_likely_unit(tmp_path, body, match):
    p = tmp_path / "u.csv"
    p.write_text(body)
    with pytest.warns(InputWarning, match=match):
        log = read_log(p)
    assert len(log.notes) == 1


def test_jittered_timestamps_are_resampled_with_a_notice(tmp_path):
    rng = np.random.default_rng(3)
    n = 3000
    t = np.arange(n) * 1e-3 + rng.uniform(-0.2e-3, 0.2e-3, n)  # +-20 % like ROS stamps
    t = np.delete(t, [700, 1500, 1501])  # and a few dropped samples
    x = 0.4 + 0.01 * t
    fz = -2.0 - np.sin(t)
    p = tmp_path / "j.csv"
    p.write_text(H + "".join(f"{float(a)!r},{float(b)!r},0.1,-0.4,0,0,{float(c)!r}\n"
                             for a, b, c in zip(t, x, fz, strict=True)))
    with pytest.warns(InputWarning, match=r"timestamps jitter by up to 3\d\.\d% of the 1 ms "
                                          r"sample interval .*3 dropped sample\(s\) bridged; "
                                          r"resampled 2997 samples onto a uniform grid of 3000"):
        log = read_log(p)
    dt = np.diff(log.t)
    assert np.ptp(dt) < 1e-12 and log.sample_time == pytest.approx(1e-3, rel=2e-4)
    assert log.t[0] == t[0] and log.t[-1] == t[-1]
    np.testing.assert_allclose(log.position[:, 0], 0.4 + 0.01 * log.t, atol=1e-12)
    np.testing.assert_allclose(log.force[:, 2], -2.0 - np.sin(log.t), atol=2e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)  # a library user can make it an error
        with pytest.raises(InputWarning):
            read_log(p)
    with pytest.raises(InputError, match="expected uniform sampling"):
        read_log(p, resample=False)


def test_cli_prints_the_notice_on_stderr(tmp_path, capsys):
    from impedance_pbd.cli import main

    rng = np.random.default_rng(4)
    t = np.arange(1500) * 1e-3 + rng.uniform(-1e-4, 1e-4, 1500)
    fz = np.where((t > 0.5) & (t < 1.0), -3.0, 0.0)
    p = tmp_path / "j.csv"
    p.write_text(H + "".join(f"{float(a)!r},0.4,0.1,-0.45,0,0,{float(c)!r}\n"
                             for a, c in zip(t, fz, strict=True)))
    assert main(["identify", str(p), "--out", str(tmp_path / "o"), "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert "impedance-pbd: warning: " in err and "resampled 1500 samples" in err
