"""CSV and Parquet files of a :class:`~impedance_pbd.simulation.SimResult`.

CSV: a first line ``# metadata: {json}``, a header line of column names, then
one row per sample, floats in their shortest round-trip form (bit for bit).
Parquet: one float64 column per signal, the metadata as JSON under the
schema-metadata key ``impedance_pbd``.
"""

from __future__ import annotations

import io
import json

import numpy as np

from impedance_pbd._io import atomic_write_bytes, atomic_write_text, to_jsonable
from impedance_pbd.errors import InputError

__all__ = ["write_csv", "read_csv", "write_parquet", "read_parquet", "exact_csv_text"]

_META_PREFIX = "# metadata: "


def exact_csv_text(names: list[str], data: np.ndarray, first_line: str | None = None) -> str:
    """The CSV of simulation results and replay plans: :func:`~impedance_pbd.logs._files.csv_text`.

    Parameters
    ----------
    names : list of str
        Column names, the header line.
    data : array, shape (n, len(names))
        Rows; every value reads back bit for bit.
    first_line : str, optional
        A line before the header (the results' ``# metadata: {json}``).

    Returns
    -------
    str
    """
    from impedance_pbd.logs._files import csv_text

    a = np.asarray(data, dtype=float)
    return csv_text({n: a[:, j] for j, n in enumerate(names)}, first_line)


def write_csv(result, path) -> None:
    """Write ``result`` to ``path`` as CSV (atomic)."""
    cols = result.columns()
    names = list(cols)
    data = np.column_stack([cols[n] for n in names])
    meta = _META_PREFIX + json.dumps(to_jsonable(result.metadata), sort_keys=True)
    atomic_write_text(path, exact_csv_text(names, data, meta))


def read_csv(path):
    """Read a CSV written by :func:`write_csv`."""
    from impedance_pbd.simulation._result import SimResult

    try:
        with open(path, encoding="utf-8") as fh:
            first = fh.readline()
            header = fh.readline()
            body = fh.read()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    meta = {}
    if first.startswith(_META_PREFIX):
        try:
            meta = json.loads(first[len(_META_PREFIX):])
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}: line 1: bad metadata JSON ({exc.msg})") from None
    else:
        header, body = first, header + body
    names = header.strip().split(",")
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path}: bad numeric data ({exc})") from None
    if data.shape[1] != len(names):
        raise InputError(f"{path}: expected {len(names)} columns per row, got {data.shape[1]}")
    return SimResult.from_columns({n: data[:, j] for j, n in enumerate(names)}, meta,
                                  source=str(path))


def write_parquet(result, path) -> None:
    """Write ``result`` to ``path`` as Parquet (atomic)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = result.columns()
    meta = json.dumps(to_jsonable(result.metadata), sort_keys=True)
    table = pa.table({k: pa.array(v, type=pa.float64()) for k, v in cols.items()})
    table = table.replace_schema_metadata({"impedance_pbd": meta})
    sink = io.BytesIO()
    pq.write_table(table, sink)
    atomic_write_bytes(path, sink.getvalue())


def read_parquet(path):
    """Read a Parquet file written by :func:`write_parquet`."""
    import pyarrow.parquet as pq

    from impedance_pbd.simulation._result import SimResult

    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot read Parquet ({exc})") from None
    md = table.schema.metadata or {}
    meta = json.loads(md[b"impedance_pbd"]) if b"impedance_pbd" in md else {}
    cols = {name: table.column(name).to_numpy() for name in table.column_names}
    return SimResult.from_columns(cols, meta, source=str(path))
