"""Reading and writing demonstration logs (CSV, gzipped CSV, Parquet).

Format: a table with a header line and at least the columns
``t,x,y,z,fx,fy,fz`` -- time in s (strictly increasing, uniformly sampled),
end-effector position in the base frame in m, and the force the end-effector
exerts on the environment in the base frame in N.  Other columns are kept
as ``DemonstrationLog.extra`` when numeric and ignored otherwise.  The
format is chosen by the file name: ``.csv``, ``.csv.gz`` (or ``.gz``),
``.parquet`` (or ``.pq``).
"""

from __future__ import annotations

import csv
import gzip
import io
import os
from pathlib import Path

import numpy as np

from impedance_pbd._io import atomic_write_bytes
from impedance_pbd.errors import InputError
from impedance_pbd.logs._log import REQUIRED_COLUMNS, DemonstrationLog, validate_samples

__all__ = ["read_log", "write_log", "log_format", "write_table"]


def log_format(path: str | os.PathLike) -> str:
    """``"csv"``, ``"csv.gz"`` or ``"parquet"`` from the file name.

    Parameters
    ----------
    path : str or path-like
        Log file name (``.csv``, ``.csv.gz``, ``.parquet``).

    Returns
    -------
    str"""
    name = Path(path).name.lower()
    if name.endswith((".parquet", ".pq")):
        return "parquet"
    if name.endswith(".gz"):
        return "csv.gz"
    if name.endswith(".csv"):
        return "csv"
    raise InputError(
        f"{path}: expected a file name ending in .csv, .csv.gz or .parquet, got {Path(path).name!r}"
    )


def _raw_cell(path: Path, fmt: str, line_no: int, column: str) -> str:
    """Text of one CSV cell (slow path, used only to word an error message)."""
    opener = gzip.open if fmt == "csv.gz" else open
    try:
        with opener(path, "rt", newline="") as fh:  # type: ignore[operator]
            reader = csv.reader(fh)
            header = next(reader)
            j = header.index(column)
            for i, row in enumerate(reader, start=2):
                if i == line_no:
                    return row[j] if j < len(row) else ""
    except (OSError, ValueError, StopIteration, csv.Error):
        pass
    return "?"


def _read_table(path: Path, fmt: str):
    import pyarrow as pa

    try:
        if fmt == "parquet":
            import pyarrow.parquet as pq

            return pq.read_table(path)
        import pyarrow.csv as pc

        return pc.read_csv(path, read_options=pc.ReadOptions(use_threads=True))
    except FileNotFoundError:
        raise InputError(f"{path}: cannot read: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: cannot read: is a directory") from None
    except PermissionError:
        raise InputError(f"{path}: cannot read: permission denied") from None
    except (pa.ArrowInvalid, pa.ArrowException, OSError, EOFError, gzip.BadGzipFile) as exc:
        msg = " ".join(str(exc).split())[:200]
        raise InputError(f"{path}: cannot read as {fmt}: {msg}") from None


def read_log(path: str | os.PathLike) -> DemonstrationLog:
    """Read and validate a demonstration log.

    Parameters
    ----------
    path : str or path-like
        ``.csv``, ``.csv.gz`` or ``.parquet`` file with the columns
        ``t,x,y,z,fx,fy,fz`` (any order; other columns ignored).

    Returns
    -------
    DemonstrationLog

    Raises
    ------
    InputError
        One line naming the file and, where it applies, the line (CSV; the
        header is line 1) or row (Parquet, 1-based) and the column: unreadable
        file, missing column, non-numeric / empty / NaN / infinite value,
        non-increasing or irregular time, fewer than 2 samples.
    """
    import pyarrow as pa

    p = Path(path)
    fmt = log_format(p)
    if not p.exists():
        raise InputError(f"{p}: cannot read: no such file")
    table = _read_table(p, fmt)
    names = list(table.column_names)
    missing = [c for c in REQUIRED_COLUMNS if c not in names]
    if missing:
        got = ",".join(names[:12]) + (",..." if len(names) > 12 else "")
        raise InputError(
            f"{p}: missing column(s) {','.join(missing)}; expected a header with "
            f"{','.join(REQUIRED_COLUMNS)}, got {got or 'no columns'}"
        )

    def label(i: int) -> str:
        return f"line {i + 2}" if fmt != "parquet" else f"row {i + 1}"

    cols: dict[str, np.ndarray] = {}
    for name in REQUIRED_COLUMNS:
        col = table.column(name)
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
            # non-numeric text somewhere: locate the first offending cell
            vals = col.to_pylist()
            for i, v in enumerate(vals):
                try:
                    float(v)
                except (TypeError, ValueError):
                    shown = v if fmt == "parquet" else _raw_cell(p, fmt, i + 2, name)
                    raise InputError(
                        f"{p}: {label(i)}, column '{name}': expected a number, got {shown!r}"
                    ) from None
            arr = np.array([float(v) for v in vals])
        else:
            if col.null_count:
                mask = np.asarray(col.is_null().to_numpy(zero_copy_only=False))
                i = int(np.nonzero(mask)[0][0])
                shown = "null" if fmt == "parquet" else repr(_raw_cell(p, fmt, i + 2, name))
                raise InputError(
                    f"{p}: {label(i)}, column '{name}': expected a finite number, got {shown}"
                )
            arr = np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64)
        cols[name] = arr
    t = cols["t"]
    pos = np.column_stack([cols["x"], cols["y"], cols["z"]])
    frc = np.column_stack([cols["fx"], cols["fy"], cols["fz"]])
    validate_samples(t, pos, frc, str(p), label)
    extra = {}
    for name in names:
        if name in REQUIRED_COLUMNS or name in extra:
            continue
        col = table.column(name)
        if pa.types.is_floating(col.type) or pa.types.is_integer(col.type):
            arr = np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64)
            if col.null_count:
                arr = arr.copy()
            extra[name] = arr
    return DemonstrationLog(t=t, position=pos, force=frc, extra=extra, source=str(p))


def write_table(columns: dict[str, np.ndarray], path: str | os.PathLike) -> Path:
    """Write named columns atomically as CSV, gzipped CSV or Parquet (by suffix).

    Floats are written in the shortest form that reads back to the same
    double; gzip output has no timestamp (deterministic bytes).

    Parameters
    ----------
    columns : dict of str to array, shape (n,)
        Named columns of equal length.
    path : str or path-like
        ``.csv``, ``.csv.gz`` or ``.parquet``.
    """
    import pyarrow as pa

    p = Path(path)
    fmt = log_format(p)
    table = pa.table({k: np.asarray(v) for k, v in columns.items()})
    buf = io.BytesIO()
    if fmt == "parquet":
        import pyarrow.parquet as pq

        pq.write_table(table, buf)
        data = buf.getvalue()
    else:
        import pyarrow.csv as pc

        for name in columns:
            if any(ch in str(name) for ch in ',"\n\r'):
                raise InputError(f"{p}: column name {name!r} cannot be written to CSV")
        buf.write((",".join(str(k) for k in columns) + "\n").encode("utf-8"))
        pc.write_csv(
            table, buf, write_options=pc.WriteOptions(include_header=False, quoting_style="none")
        )
        data = buf.getvalue()
        if fmt == "csv.gz":
            data = gzip.compress(data, compresslevel=6, mtime=0)
    return atomic_write_bytes(p, data)


def write_log(log: DemonstrationLog, path: str | os.PathLike) -> Path:
    """Write a log atomically; the format follows the suffix (see :func:`read_log`).

    Columns: ``t,x,y,z,fx,fy,fz`` then the extra columns.

    Parameters
    ----------
    log : DemonstrationLog
    path : str or path-like
        ``.csv``, ``.csv.gz`` or ``.parquet``.
    """
    return write_table(log.columns(), path)
