"""Demonstration logs: round trips and one-line validation errors (logs module)."""

import gzip
import os

import numpy as np
import pytest

from impedance_pbd.errors import InputError
from impedance_pbd.logs import DemonstrationLog, log_format, read_log, write_log

HEADER = "t,x,y,z,fx,fy,fz\n"


def _log(n=200, seed=0):
    rng = np.random.default_rng(seed)
    return DemonstrationLog(
        t=np.arange(n) * 1e-3 + 12.5,
        position=rng.standard_normal((n, 3)) * 0.3,
        force=rng.standard_normal((n, 3)) * 7.0,
        extra={"q1": rng.standard_normal(n), "tau2": rng.standard_normal(n)},
        source="memory",
    )


@pytest.mark.parametrize("name", ["log.csv", "log.csv.gz", "log.parquet"])
def test_round_trip_is_exact(tmp_path, name):
    log = _log()
    path = write_log(log, tmp_path / name)
    back = read_log(path)
    np.testing.assert_array_equal(back.t, log.t)
    np.testing.assert_array_equal(back.position, log.position)
    np.testing.assert_array_equal(back.force, log.force)
    assert list(back.extra) == ["q1", "tau2"]
    np.testing.assert_array_equal(back.extra["q1"], log.extra["q1"])
    assert back.source == str(path)
    # atomic write leaves no temporary files; writing twice gives the same bytes
    assert sorted(os.listdir(tmp_path)) == [name]
    first = path.read_bytes()
    write_log(log, path)
    assert path.read_bytes() == first


def test_csv_header_and_gzip_content(tmp_path):
    write_log(_log(5), tmp_path / "a.csv")
    text = (tmp_path / "a.csv").read_text()
    assert text.startswith("t,x,y,z,fx,fy,fz,q1,tau2\n")
    write_log(_log(5), tmp_path / "a.csv.gz")
    assert gzip.decompress((tmp_path / "a.csv.gz").read_bytes()).decode() == text


def test_columns_in_any_order_and_text_columns_ignored(tmp_path):
    p = tmp_path / "b.csv"
    p.write_text("note,fz,fy,fx,z,y,x,t\nhello,1,2,3,0.4,0.5,0.6,0\nworld,1,2,3,0.4,0.5,0.6,0.002\n")
    log = read_log(p)
    np.testing.assert_array_equal(log.position[0], [0.6, 0.5, 0.4])
    np.testing.assert_array_equal(log.force[0], [3, 2, 1])
    assert log.extra == {}
    assert log.sample_time == pytest.approx(0.002)


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "body,match",
    [
        ("t,x,y,z,fx,fy\n0,0,0,0,0,0\n", r"missing column\(s\) fz"),
        (HEADER + "0,0,0,0,0,0,0\n0.001,0,nan,0,0,0,0\n", r"line 3, column 'y': .*'nan'"),
        (HEADER + "0,0,0,0,0,0,0\n0.001,0,,0,0,0,0\n", r"line 3, column 'y': .*finite"),
        (HEADER + "0,0,0,0,0,0,0\n0.001,0,0,0,inf,0,0\n", r"line 3, column 'fx': .*inf"),
        (HEADER + "0,0,0,0,0,0,0\n0.001,0,0,0,abc,0,0\n", r"line 3, column 'fx': .*'abc'"),
        (HEADER + "0,0,0,0,0,0,0\n0.001,0,0,0,0,0,0\n0.001,0,0,0,0,0,0\n",
         r"line 4, column 't': expected strictly increasing"),
        (HEADER + "".join(f"{t},0,0,0,0,0,0\n" for t in (0, 0.001, 0.002, 0.0065, 0.0075)),
         r"line 5, column 't': a gap of 0.0045 s"),
        (HEADER + "0,0,0,0,0,0,0\n", "expected at least 2 samples"),
        ("", "the file is empty"),
    ],
)
def test_bad_csv_gives_one_line_error_naming_file_line_column(tmp_path, body, match):
    p = _write(tmp_path, "bad.csv", body)
    with pytest.raises(InputError, match=match) as exc:
        read_log(p)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(str(p))


def test_bad_parquet_rows_and_unreadable_files(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = {c: [0.0, 0.001, 0.002] if c == "t" else [0.0, 1.0, 2.0] for c in
            ("t", "x", "y", "z", "fx", "fy", "fz")}
    cols["fy"] = [0.0, float("nan"), 1.0]
    pq.write_table(pa.table(cols), tmp_path / "n.parquet")
    with pytest.raises(InputError, match=r"row 2, column 'fy'"):
        read_log(tmp_path / "n.parquet")
    (tmp_path / "junk.parquet").write_text("not parquet")
    with pytest.raises(InputError, match="is text, not a Parquet file"):
        read_log(tmp_path / "junk.parquet")
    (tmp_path / "junk.csv.gz").write_bytes(b"not gzip at all")
    with pytest.raises(InputError, match="is not gzip-compressed"):
        read_log(tmp_path / "junk.csv.gz")
    with pytest.raises(InputError, match="no such file"):
        read_log(tmp_path / "missing.csv")
    with pytest.raises(InputError, match=r"\.csv, \.csv\.gz or \.parquet"):
        log_format("log.txt")


def test_log_type_validates_arrays():
    t = np.arange(4) * 1e-3
    with pytest.raises(InputError, match=r"sample 2, column 'fz'"):
        f = np.zeros((4, 3))
        f[2, 2] = np.inf
        DemonstrationLog(t, np.zeros((4, 3)), f)
    with pytest.raises(InputError, match="expected t"):
        DemonstrationLog(t, np.zeros((4, 2)), np.zeros((4, 3)))
    with pytest.raises(InputError, match="clashes"):
        DemonstrationLog(t, np.zeros((4, 3)), np.zeros((4, 3)), extra={"x": np.zeros(4)})
    log = DemonstrationLog(t, np.zeros((4, 3)), np.zeros((4, 3)))
    assert log.n_samples == 4 and log.duration == pytest.approx(0.003)
    with pytest.raises(ValueError):
        log.t[0] = 1.0  # arrays are read-only
