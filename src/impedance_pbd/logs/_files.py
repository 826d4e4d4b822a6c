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
import re
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from impedance_pbd._io import atomic_write_bytes
from impedance_pbd.errors import InputError, warn_input
from impedance_pbd.logs._log import (
    ORIENTATION_COLUMNS,
    REQUIRED_COLUMNS,
    TIME_TOLERANCE,
    TORQUE_COLUMNS,
    DemonstrationLog,
    check_time,
    resample_uniform,
    unit_warnings,
    validate_samples,
)

__all__ = ["read_log", "write_log", "log_format", "write_table", "TIME_UNITS", "POSITION_UNITS",
           "FORCE_UNITS"]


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


_SNIFF_BYTES = 1 << 16

#: Leading bytes of formats a log is sometimes confused with.
_MAGIC = (
    (b"\x1f\x8b", "gzip-compressed"),
    (b"PAR1", "a Parquet file"),
    (b"PK\x03\x04", "a ZIP archive (an .xlsx workbook or .npz?)"),
    (b"\x89HDF\r\n\x1a\n", "an HDF5 file"),
    (b"\x93NUMPY", "a NumPy .npy file"),
    (b"BZh", "bzip2-compressed"),
    (b"\xfd7zXZ\x00", "xz-compressed"),
    (b"(\xb5/\xfd", "zstd-compressed"),
    (b"#ROSBAG", "a ROS bag"),
    (b"\x89MCAP", "an MCAP file"),
    (b"\x89PNG", "a PNG image"),
    (b"%PDF", "a PDF document"),
    (b"SQLite format 3\x00", "an SQLite database"),
)

_RENAME = {"gzip-compressed": ".csv.gz", "a Parquet file": ".parquet"}

# bytes that never occur in CSV text (tab, LF, CR are fine)
_CONTROL = bytes(range(0, 9)) + b"\x0b\x0c" + bytes(range(14, 32)) + b"\x7f"


def _kind_of(head: bytes) -> str | None:
    """What a file that is not the expected format looks like, from its first bytes."""
    for magic, kind in _MAGIC:
        if head.startswith(magic):
            return kind
    if head.startswith((b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")):
        return "UTF-32 text"
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "UTF-16 text"
    if len(head) >= 4 and b"\x00" in head:
        even, odd = head[0::2], head[1::2]
        if odd.count(0) > 0.4 * len(odd) or even.count(0) > 0.4 * len(even):
            return "UTF-16 text"
        return "binary data (NUL bytes)"
    return None


def _text_problem(data: bytes, complete: bool) -> str | None:
    """The first place where ``data`` is not UTF-8 CSV text: ``"line L, column C: ..."``."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    bad = next((i for i, b in enumerate(data) if b in _CONTROL), None)
    try:
        data.decode("utf-8")
        enc = None
    except UnicodeDecodeError as exc:
        # a multi-byte character cut by the end of a partial read is not an error
        enc = None if (not complete and exc.start >= len(data) - 4) else exc.start
    cands = [i for i in (bad, enc) if i is not None]
    if not cands:
        return None
    i = min(cands)
    line = data.count(b"\n", 0, i) + 1
    col = i - (data.rfind(b"\n", 0, i) + 1) + 1
    if i == enc and i != bad:
        return (f"line {line}, column {col}: byte 0x{data[i]:02x} is not UTF-8 text (Latin-1 or "
                f"another 8-bit encoding?); save the file as UTF-8")
    return f"line {line}, column {col}: control byte 0x{data[i]:02x}: binary data, not CSV text"


def _head(p: Path, fmt: str) -> tuple[bytes, bool]:
    """First bytes of the file's (decompressed) content and whether that is all of it."""
    try:
        with open(p, "rb") as fh:
            raw = fh.read(_SNIFF_BYTES + 1)
    except IsADirectoryError:
        raise InputError(f"{p}: cannot read: is a directory") from None
    except PermissionError:
        raise InputError(f"{p}: cannot read: permission denied") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if not raw:
        raise InputError(f"{p}: the file is empty; expected a header line "
                         f"{','.join(REQUIRED_COLUMNS)} and samples")
    kind = _kind_of(raw[:64])
    if fmt == "parquet":
        if kind == "a Parquet file":
            return raw, False
        if kind is None and _text_problem(raw[:_SNIFF_BYTES], len(raw) <= _SNIFF_BYTES) is None:
            raise InputError(f"{p}: is text, not a Parquet file; a CSV log must be named .csv")
        hint = f"; name it {_RENAME[kind]}" if kind in _RENAME else ""
        raise InputError(f"{p}: is not a Parquet file ({kind or 'unrecognised binary data'})"
                         f"{hint}")
    if fmt == "csv.gz":
        if kind != "gzip-compressed":
            if kind is None:
                raise InputError(f"{p}: is not gzip-compressed (plain text?): name it .csv")
            hint = f"; name it {_RENAME[kind]}" if kind in _RENAME else ""
            raise InputError(f"{p}: is not gzip-compressed: it is {kind}{hint}")
        try:
            with gzip.open(p, "rb") as fh:
                data = fh.read(_SNIFF_BYTES + 1)
        except (OSError, EOFError, zlib.error) as exc:
            raise InputError(f"{p}: is a corrupt or truncated gzip file "
                             f"({' '.join(str(exc).split())[:80]})") from None
        if not data:
            raise InputError(f"{p}: the compressed file is empty; expected a header line")
        inner = _kind_of(data[:64])
        if inner is not None:
            raise InputError(f"{p}: the decompressed content is {inner}, not CSV text")
        prob = _text_problem(data[:_SNIFF_BYTES], len(data) <= _SNIFF_BYTES)
        if prob is not None:
            raise InputError(f"{p}: {prob}")
        return data, len(data) <= _SNIFF_BYTES
    if kind is not None:
        if kind in _RENAME:
            raise InputError(f"{p}: is {kind}, not CSV text: name it {_RENAME[kind]}")
        if kind.endswith("text"):
            raise InputError(f"{p}: is {kind}; save it as UTF-8 (or ASCII) CSV")
        raise InputError(f"{p}: is {kind}, not CSV text")
    prob = _text_problem(raw[:_SNIFF_BYTES], len(raw) <= _SNIFF_BYTES)
    if prob is not None:
        raise InputError(f"{p}: {prob}")
    return raw, len(raw) <= _SNIFF_BYTES


def _open_text(p: Path, fmt: str):
    opener = gzip.open if fmt == "csv.gz" else open
    return opener(p, "rt", newline="", encoding="utf-8-sig", errors="strict")


def _parse_header(head: bytes, p: Path) -> list[str]:
    text = head.decode("utf-8-sig", errors="ignore")
    first = text.splitlines()[0] if text.splitlines() else ""
    try:
        names = next(csv.reader([first]), [])
    except csv.Error:
        names = []
    if not first.strip():
        raise InputError(f"{p}: line 1 is empty; expected a header line "
                         f"{','.join(REQUIRED_COLUMNS)}")
    stripped = [n.strip() for n in names]
    seen: dict[str, int] = {}
    for j, n in enumerate(stripped):
        if n in seen:
            raise InputError(f"{p}: line 1: column {n!r} appears twice in the header (fields "
                             f"{seen[n] + 1} and {j + 1}); expected each column once")
        seen[n] = j
    return names


_NUMBER = re.compile(r"\s*[+-]?(\d+\.?\d*([eE][+-]?\d+)?|\.\d+([eE][+-]?\d+)?|nan|NaN|inf|"
                     r"Inf|infinity|Infinity)\s*")


def _shown(text: str) -> str:
    """A cell for a message: quoted, cut to 40 characters, no control characters."""
    if any(ord(c) < 32 or ord(c) == 127 for c in text):
        return "a cell with control characters"
    return repr(text if len(text) <= 40 else text[:37] + "...")


def _scan_csv(p: Path, fmt: str, names: list[str]):
    """Walk the CSV text row by row: ``(line, fields)`` of every non-empty row after the header.

    Raises InputError for undecodable text (line and column) and CSV syntax errors.
    """
    # undecodable or binary bytes anywhere: found on the raw bytes, by line
    opener = gzip.open if fmt == "csv.gz" else open
    line0 = 1
    with opener(p, "rb") as fh:
        carry = b""
        first = True
        while True:
            chunk = fh.read(1 << 20)
            done = not chunk
            data = carry + chunk
            if first and data.startswith(b"\xef\xbb\xbf"):
                data = data[3:]
            first = False
            cut = len(data) if done else data.rfind(b"\n") + 1
            block, carry = data[:cut], data[cut:]
            prob = _text_problem(block, True)
            if prob is not None:
                m = re.match(r"line (\d+)(.*)", prob)
                assert m is not None  # _text_problem's messages start "line N"
                raise InputError(f"{p}: line {int(m.group(1)) + line0 - 1}{m.group(2)}")
            line0 += block.count(b"\n")
            if done:
                break
    with _open_text(p, fmt) as fh:
        reader = csv.reader(fh, strict=True)
        try:
            next(reader)
            for row in reader:
                if row:
                    yield reader.line_num, row
        except csv.Error as exc:
            raise InputError(f"{p}: line {reader.line_num}: not valid CSV ({exc})") from None


def _locate_csv_problem(p: Path, fmt: str, names: list[str]) -> None:
    """Raise an InputError naming the first line (and column) pyarrow could not read."""
    req = {n.strip(): j for j, n in enumerate(names) if n.strip() in REQUIRED_COLUMNS}
    for line, row in _scan_csv(p, fmt, names):
        if len(row) != len(names):
            what = "short or truncated row" if len(row) < len(names) else "long row"
            raise InputError(f"{p}: line {line}: expected {len(names)} fields as in the header, "
                             f"got {len(row)} (a {what})")
        for name, j in req.items():
            cell = row[j]
            if cell.strip() and not _NUMBER.fullmatch(cell):
                what = " (a boolean)" if cell.strip().lower() in ("true", "false") else ""
                raise InputError(f"{p}: line {line}, column '{name}': expected a "
                                 f"number, got {_shown(cell)}{what}")


def _row_line(p: Path, fmt: str, names: list[str], i: int) -> tuple[str, str]:
    """(label, raw cell text) of data row ``i`` (0-based) for a message (slow path)."""
    try:
        for k, (line, row) in enumerate(_scan_csv(p, fmt, names)):
            if k == i:
                return f"line {line}", ",".join(row)
    except (InputError, OSError, ValueError):
        pass
    return f"line {i + 2}", ""


def _sanitize(msg: str) -> str:
    """An arrow error message without echoed row contents or control characters."""
    msg = re.sub(r"(Expected \d+ columns, got \d+)(:.*)?", r"\1", " ".join(msg.split()))
    msg = re.sub(r"invalid value '.*", "invalid value", msg)
    msg = "".join(c if 32 <= ord(c) < 127 else "?" for c in msg)
    return msg[:160]


def _read_table(path: Path, fmt: str):
    import pyarrow as pa

    names: list[str] = []
    head, _complete = _head(path, fmt)
    try:
        if fmt == "parquet":
            import pyarrow.parquet as pq

            return pq.read_table(path), names
        import pyarrow.csv as pc

        names = _parse_header(head, path)
        types = {n: pa.float64() for n in names if n.strip() in REQUIRED_COLUMNS}
        table = pc.read_csv(path, read_options=pc.ReadOptions(use_threads=True),
                            convert_options=pc.ConvertOptions(column_types=types))
        return table, names
    except FileNotFoundError:
        raise InputError(f"{path}: cannot read: no such file") from None
    except PermissionError:
        raise InputError(f"{path}: cannot read: permission denied") from None
    except (pa.ArrowInvalid, pa.ArrowException, OSError, EOFError, zlib.error) as exc:
        if fmt != "parquet":
            _locate_csv_problem(path, fmt, names)
        raise InputError(f"{path}: cannot read as {fmt}: {_sanitize(str(exc))}") from None


def _numeric(col, fmt: str, name: str, where: Callable[[int], str], p: Path) -> np.ndarray:
    """A required column as float64 (nulls -> NaN), or an InputError naming its type."""
    import pyarrow as pa
    import pyarrow.compute as pc

    ty = col.type
    if pa.types.is_boolean(ty):
        raise InputError(f"{p}: column '{name}' holds booleans (true/false), not numbers; "
                         f"expected {_UNITS[name]}")
    if pa.types.is_timestamp(ty) or pa.types.is_date(ty) or pa.types.is_time(ty) or (
            pa.types.is_duration(ty)):
        raise InputError(f"{p}: column '{name}' holds {ty} values, not numbers; expected "
                         f"{_UNITS[name]}")
    if pa.types.is_null(ty):
        raise InputError(f"{p}: {where(0)}, column '{name}': expected a finite number, got an "
                         f"empty cell")
    if pa.types.is_string(ty) or pa.types.is_large_string(ty):
        vals = col.to_pylist()
        out = np.empty(len(vals))
        for i, v in enumerate(vals):
            if v is None or not _NUMBER.fullmatch(v):
                shown = "an empty cell" if v is None or not v.strip() else _shown(v)
                raise InputError(f"{p}: {where(i)}, column '{name}': expected a number, got "
                                 f"{shown}")
            out[i] = float(v)
        return out
    if not (pa.types.is_floating(ty) or pa.types.is_integer(ty) or pa.types.is_decimal(ty)):
        raise InputError(f"{p}: column '{name}' holds {ty} values, not numbers; expected "
                         f"{_UNITS[name]}")
    if not pa.types.is_floating(ty):
        col = pc.cast(col, pa.float64())
    return np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64)


_UNITS = {"t": "the time in s", "x": "a position in m", "y": "a position in m",
          "z": "a position in m", "fx": "a force in N", "fy": "a force in N",
          "fz": "a force in N"}


def _canonical_names(p: Path, table, raw_names: list[str], columns: dict[str, str] | None):
    """Step 1 of :func:`read_log`: the table with canonical names, checked (duplicates,
    the column map, the required columns).  Returns ``(table, names, raw_names)``."""
    names = [str(n).strip() for n in table.column_names]
    seen: dict[str, int] = {}
    for j, n in enumerate(names):
        if n in seen:
            raise InputError(f"{p}: column {n!r} appears twice (columns {seen[n] + 1} and "
                             f"{j + 1}); expected each column once")
        seen[n] = j
    shown = [n if n.isprintable() else "?" for n in names[:12]]
    got = ",".join(shown) + (",..." if len(names) > 12 else "")
    names, raw_names = _apply_column_map(p, names, raw_names, columns or {}, got)
    table = table.rename_columns(names)
    missing = [c for c in REQUIRED_COLUMNS if c not in names]
    if missing:
        hint = (" (--columns t=...,x=... or a log profile maps other names)"
                if not columns else "")
        raise InputError(
            f"{p}: missing column(s) {','.join(missing)}; expected a header with "
            f"{','.join(REQUIRED_COLUMNS)}, got {got or 'no columns'}{hint}"
        )
    return table, names, raw_names


def _required_arrays(p: Path, fmt: str, table, raw_names: list[str], where,
                     raw_cache: dict[int, tuple[str, str]]) -> dict[str, np.ndarray]:
    """Step 2 of :func:`read_log`: ``t,x,y,z,fx,fy,fz`` as float arrays; an empty or null
    cell is an error naming its line (CSV) or row (Parquet) and column."""
    cols: dict[str, np.ndarray] = {}
    for name in REQUIRED_COLUMNS:
        col = table.column(name)
        arr = _numeric(col, fmt, name, where, p)
        if col.null_count:
            i = int(np.nonzero(np.asarray(col.is_null().to_numpy(zero_copy_only=False)))[0][0])
            shown = "an empty cell"
            if fmt != "parquet":
                j = [n.strip() for n in raw_names].index(name)
                lab = where(i)
                row = next(csv.reader([raw_cache.get(i, ("", ""))[1]]), [])
                cell = row[j] if j < len(row) else ""
                shown = _shown(cell) if cell.strip() else "an empty cell"
                raise InputError(f"{p}: {lab}, column '{name}': expected a finite number, got "
                                 f"{shown}")
            raise InputError(f"{p}: {where(i)}, column '{name}': expected a finite number, got "
                             f"null")
        cols[name] = arr
    return cols


def _extra_columns(table, names: list[str]) -> dict[str, np.ndarray]:
    """Step 3 of :func:`read_log`: the other numeric, finite columns (others are ignored)."""
    import pyarrow as pa

    extra = {}
    for name in names:
        if name in REQUIRED_COLUMNS or name in extra:
            continue
        col = table.column(name)
        if pa.types.is_floating(col.type) or pa.types.is_integer(col.type):
            arr = np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64)
            if np.all(np.isfinite(arr)):  # columns with gaps or NaN are ignored
                extra[name] = arr
    return extra


def read_log(path: str | os.PathLike, resample: bool = True,
             columns: dict[str, str] | None = None, position_unit: str = "m",
             time_unit: str = "s", force_unit: str = "N") -> DemonstrationLog:
    """Read and validate a demonstration log; resample jittered timestamps.

    Parameters
    ----------
    path : str or path-like
        ``.csv``, ``.csv.gz`` or ``.parquet`` file with the columns
        ``t,x,y,z,fx,fy,fz`` (any order, whitespace around names ignored;
        other columns ignored, numeric finite ones kept as ``extra``;
        ``qx,qy,qz,qw``, when all four are there, are the end-effector
        orientation and are normalised).
    columns : dict of str to str, optional
        Column map, canonical name -> the file's name (e.g. ``{"t": "time",
        "x": "ee_x"}``); unmapped canonical names are looked up as they are.
    position_unit : {"m", "cm", "mm", "um"}
        Unit of ``x, y, z`` in the file (converted to m).
    time_unit : {"s", "ms", "us", "ns"}
        Unit of ``t`` in the file (converted to s).
    force_unit : {"N", "mN"}
        Unit of ``fx, fy, fz`` in the file (converted to N).
    resample : bool
        Timestamps that jitter (intervals more than ``TIME_TOLERANCE`` from
        the median, as a ROS system records them) are resampled onto a
        uniform grid by linear interpolation, with an
        :class:`~impedance_pbd.errors.InputWarning` giving the largest jitter
        (``False``: such a log is an error).

    Returns
    -------
    DemonstrationLog
        Uniformly sampled; its ``sample_time`` is the log's own (s); its
        ``notes`` hold the warnings issued while reading.

    Raises
    ------
    InputError
        One line naming the file and, where it applies, the line (CSV; the
        header is line 1) or row (Parquet, 1-based) and the column:
        unreadable, empty, binary, compressed-but-misnamed, UTF-16 or
        non-UTF-8 file (never echoed); a short or long row; a missing or
        duplicated column; a non-numeric (text, boolean, timestamp) column or
        cell; an empty, NaN or infinite value; non-increasing time; a gap of
        more than ``MAX_GAP`` sample intervals; magnitudes no demonstration has
        (``|position| > MAX_POSITION`` m, ``|force| > MAX_FORCE`` N, a sample
        interval above ``MAX_SAMPLE_TIME`` or below ``MIN_SAMPLE_TIME`` s);
        fewer than 2 samples.

    Warns
    -----
    InputWarning
        Resampled timestamps; values that look like a unit mistake
        (positions beyond ``WARN_POSITION`` m: millimetres?; a sample interval
        of ``WARN_SAMPLE_TIME`` s or more: milliseconds?).
    """
    p = Path(path)
    fmt = log_format(p)
    if not os.path.lexists(p):
        raise InputError(f"{p}: cannot read: no such file")
    table, raw_names = _read_table(p, fmt)
    table, names, raw_names = _canonical_names(p, table, raw_names, columns)
    scale_t = _unit_factor(time_unit, TIME_UNITS, "--time-unit")
    scale_p = _unit_factor(position_unit, POSITION_UNITS, "--position-unit")
    scale_f = _unit_factor(force_unit, FORCE_UNITS, "--force-unit")
    if table.num_rows < 2:
        raise InputError(f"{p}: expected at least 2 samples, got {table.num_rows}")

    raw_cache: dict[int, tuple[str, str]] = {}

    def where(i: int) -> str:
        if fmt == "parquet":
            return f"row {i + 1}"
        if i not in raw_cache:
            raw_cache[i] = _row_line(p, fmt, raw_names, i)
        return raw_cache[i][0]

    cols = _required_arrays(p, fmt, table, raw_names, where, raw_cache)
    t = cols["t"] * scale_t if scale_t != 1.0 else cols["t"]
    pos = np.column_stack([cols["x"], cols["y"], cols["z"]]) * scale_p
    frc = np.column_stack([cols["fx"], cols["fy"], cols["fz"]]) * scale_f
    validate_samples(t, pos, frc, str(p), where, uniform=False)
    extra = _extra_columns(table, names)
    notes: list[str] = []
    grid = check_time(t, str(p), where)
    if grid is not None:
        if not resample:
            T, jitter, i = grid
            raise InputError(f"{p}: {where(i)}, column 't': expected uniform sampling (interval "
                             f"{T:.6g} s within {TIME_TOLERANCE:.0%}), got timestamps jittering "
                             f"by up to {jitter:.1%}")
        t, pos, frc, extra, note = resample_uniform(t, pos, frc, extra, str(p), where)
        notes.append(note)
    if all(c in extra for c in ORIENTATION_COLUMNS):
        from impedance_pbd.logs._frames import quat_normalize

        q = quat_normalize(np.column_stack([extra[c] for c in ORIENTATION_COLUMNS]), str(p))
        extra.update({c: q[:, j] for j, c in enumerate(ORIENTATION_COLUMNS)})
    notes += unit_warnings(t, pos, str(p))
    for note in notes:
        warn_input(note)
    return DemonstrationLog(t=t, position=pos, force=frc, extra=extra, source=str(p),
                            notes=tuple(notes))


#: Units accepted for the file's columns and their factor to SI.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
POSITION_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}
FORCE_UNITS = {"N": 1.0, "mN": 1e-3}


def _unit_factor(unit: str, table: dict[str, float], option: str) -> float:
    if unit not in table:
        raise InputError(f"{option}: expected one of {', '.join(table)}, got {unit!r}")
    return table[unit]


def _apply_column_map(p: Path, names: list[str], raw_names: list[str],
                      columns: dict[str, str], got: str) -> tuple[list[str], list[str]]:
    """The file's column names with the mapped ones renamed to their canonical names."""
    if not columns:
        return names, raw_names
    known = set(REQUIRED_COLUMNS) | set(ORIENTATION_COLUMNS) | set(TORQUE_COLUMNS)
    rename: dict[str, str] = {}
    for canon, src in columns.items():
        if canon not in known:
            raise InputError(f"--columns: unknown column {canon!r}; expected some of "
                             f"{','.join(sorted(known))}")
        if src not in names:
            raise InputError(f"{p}: column {src!r} (given for {canon!r} by the column map) is "
                             f"not in the file; it has {got or 'no columns'}")
        if src in rename:
            raise InputError(f"--columns: column {src!r} is mapped twice ({rename[src]!r} "
                             f"and {canon!r})")
        rename[src] = canon
    for n in names:
        if n in rename.values() and n not in rename:
            raise InputError(f"{p}: the file has a column {n!r} and the column map names "
                             f"another column for it; map or rename one of them")
    new = [rename.get(n, n) for n in names]
    raw = [rename.get(n.strip(), n.strip()) for n in raw_names]
    return new, raw


def write_table(columns: dict[str, np.ndarray], path: str | os.PathLike,
                missing_as_empty: bool = False) -> Path:
    """Write named columns atomically as CSV, gzipped CSV or Parquet (by suffix).

    Floats are written in the shortest form that reads back to the same
    double; gzip output has no timestamp (deterministic bytes).

    Parameters
    ----------
    columns : dict of str to array, shape (n,)
        Named columns of equal length.
    path : str or path-like
        ``.csv``, ``.csv.gz`` or ``.parquet``.
    missing_as_empty : bool
        Write NaN and +-Inf (undefined values) as missing: an empty CSV field,
        a Parquet null.
    """
    import pyarrow as pa

    p = Path(path)
    fmt = log_format(p)

    def col(v):
        a = np.asarray(v)
        if missing_as_empty and a.dtype.kind == "f":
            return pa.array(a, mask=~np.isfinite(a))
        return a

    table = pa.table({k: col(v) for k, v in columns.items()})
    buf = io.BytesIO()
    if fmt == "parquet":
        import pyarrow.parquet as pq

        pq.write_table(table, buf)
        data = buf.getvalue()
    else:
        for name in columns:
            if any(ch in str(name) for ch in ',"\n\r'):
                raise InputError(f"{p}: column name {name!r} cannot be written to CSV")
        data = _csv_bytes(table)
        if fmt == "csv.gz":
            data = gzip.compress(data, compresslevel=6, mtime=0)
    return atomic_write_bytes(p, data)


def _csv_bytes(table, first_line: str | None = None) -> bytes:
    """The project's one CSV dialect: a header, then shortest round-trip floats."""
    import pyarrow.csv as pc

    buf = io.BytesIO()
    if first_line is not None:
        buf.write((first_line + "\n").encode("utf-8"))
    buf.write((",".join(str(k) for k in table.column_names) + "\n").encode("utf-8"))
    pc.write_csv(
        table, buf, write_options=pc.WriteOptions(include_header=False, quoting_style="none")
    )
    return buf.getvalue()


def csv_text(columns: dict[str, np.ndarray], first_line: str | None = None) -> str:
    """Named columns as the CSV text :func:`write_table` writes (one dialect for all).

    Logs, simulation results and replay plans share it: a header line, one
    row per sample, floats in the shortest form that reads back to the same
    double (bit for bit).

    Parameters
    ----------
    columns : dict of str to array, shape (n,)
        Named columns of equal length.
    first_line : str, optional
        A line before the header (the simulation results' ``# metadata: {json}``).

    Returns
    -------
    str
    """
    import pyarrow as pa

    table = pa.table({k: np.asarray(v) for k, v in columns.items()})
    return _csv_bytes(table, first_line).decode("utf-8")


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
