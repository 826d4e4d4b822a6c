"""Fleets of demonstration logs: ``identify`` / ``plan`` on many logs at once.

``impedance-pbd identify LOG LOG ... --out DIR`` (or a directory of logs)
runs the single-log command on every log in parallel worker processes,
writes each log's outputs into its own folder ``DIR/<log name>/`` (each staged
and moved in atomically, as for one log) and a table comparing them,
``DIR/fleet.csv`` and ``DIR/fleet.json``: per log the exit status, the main
contact segment (the longest in contact: start, end, apparent and environment
stiffness, normal, surface point), the number of contact segments and the
warnings.  A log that fails is a row with its error; the others go on.  The
command then exits with status 2 and one line naming how many failed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import warnings
from pathlib import Path
from typing import Any, cast

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.errors import InputError, InputWarning

__all__ = ["LOG_SUFFIXES", "expand_logs", "folder_names", "run_fleet", "fleet_dispatch",
           "FLEET_COLUMNS"]

#: Files a directory contributes to a fleet (and ROS 2 bag directories inside it).
LOG_SUFFIXES = (".csv", ".csv.gz", ".parquet", ".bag", ".mcap", ".h5", ".hdf5")


def _is_bag_dir(p: Path) -> bool:
    from impedance_pbd.logs._ros import is_bag

    return p.is_dir() and bool(is_bag(p))

#: Columns of ``fleet.csv``.
FLEET_COLUMNS = ("log", "folder", "status", "error", "contacts", "start", "end",
                 "apparent_stiffness", "environment_stiffness", "normal_x", "normal_y",
                 "normal_z", "surface_x", "surface_y", "surface_z", "n_warnings", "warnings")


def expand_logs(paths: list[str]) -> list[Path]:
    """The logs named by ``paths``: files as given, directories by their log files.

    Parameters
    ----------
    paths : list of str
        Log files and directories (a directory contributes its files ending in
        :data:`LOG_SUFFIXES` and its ROS 2 bag directories, sorted by name, not
        recursively; a ROS 2 bag directory is one source).

    Returns
    -------
    list of Path
        In order, without duplicates.
    """
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir() and not _is_bag_dir(p):
            found = sorted(f for f in p.iterdir()
                           if (f.is_file() and f.name.lower().endswith(LOG_SUFFIXES))
                           or _is_bag_dir(f))
            if not found:
                raise InputError(f"{p}: a directory without logs (files ending in "
                                 f"{', '.join(LOG_SUFFIXES)})")
            out += found
        else:
            out.append(p)
    seen: set = set()
    uniq = []
    for p in out:
        k = os.path.abspath(p)
        if k not in seen:
            seen.add(k)
            uniq.append(p)
    return uniq


def _stem(p: Path) -> str:
    name = p.name
    for s in LOG_SUFFIXES:
        if name.lower().endswith(s):
            return name[: -len(s)] or name
    return p.stem or name


def folder_names(logs: list[Path]) -> list[str]:
    """One output folder name per log: its name without the suffix, made unique."""
    names: list[str] = []
    for p in logs:
        base = _stem(p)
        n, k = base, 2
        while n in names:
            n = f"{base}-{k}"
            k += 1
        names.append(n)
    return names


def _run_one(handler, ns: dict, log: str, out: str) -> dict[str, Any]:
    """One log through the single-log command, in a worker; output captured."""
    args = argparse.Namespace(**ns)
    args.log = log
    args.out = out
    buf_out, buf_err = io.StringIO(), io.StringIO()
    rc, error = 0, None
    with contextlib.redirect_stdout(buf_out), contextlib.redirect_stderr(buf_err), \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InputWarning)
        try:
            rc = int(handler(args) or 0)
        except InputError as exc:
            rc, error = 2, (str(exc).splitlines()[0] if str(exc) else "InputError")
        except Exception as exc:  # recorded; the fleet goes on
            rc, error = 1, f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    notes = [" ".join(str(w.message).split()) for w in caught
             if issubclass(w.category, InputWarning)]
    return {"log": log, "out": out, "status": rc, "error": error, "notes": notes,
            "stdout": buf_out.getvalue(), "stderr": buf_err.getvalue()}


def _row(res: dict[str, Any], folder: str) -> dict[str, Any]:
    row: dict[str, Any] = {c: None for c in FLEET_COLUMNS}
    row.update(log=res["log"], folder=folder, status=res["status"], error=res["error"])
    warn = list(res["notes"])
    path = Path(res["out"]) / "identification.json"
    if res["status"] == 0 and path.is_file():
        d = json.loads(path.read_text(encoding="utf-8"))
        warn += [str(w) for w in d.get("warnings", [])]
        segs = [s for s in d.get("segments", []) if s.get("in_contact")]
        row["contacts"] = len(segs)
        if segs:
            s = max(segs, key=lambda s: s["end_time"] - s["start_time"])
            row.update(start=s["start_time"], end=s["end_time"],
                       apparent_stiffness=s.get("apparent_stiffness"),
                       environment_stiffness=s.get("environment_stiffness"))
            for key, pre in (("normal", "normal_"), ("surface_point", "surface_")):
                v = s.get(key)
                if v is not None:
                    for a, x in zip(AXIS_NAMES, v, strict=False):
                        row[pre + a] = x
    row["n_warnings"] = len(warn)
    row["warnings"] = " | ".join(warn)
    return row


def _csv_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    s = str(v)
    if any(c in s for c in ',"\n'):
        s = '"' + s.replace('"', '""') + '"'
    return s


def run_fleet(args: argparse.Namespace, handler, logs: list[Path], workers: int | None = None
              ) -> list[dict[str, Any]]:
    """Run ``handler`` on every log in parallel; write per-log folders and the fleet table.

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments; ``log`` and ``out`` are replaced per log
        (``out`` is the fleet's directory).
    handler : callable
        The single-log command (a module-level function: it is sent to the
        worker processes by name).
    logs : list of Path
    workers : int, optional
        Worker processes (default: every core, at most one per log; 1 = in
        this process).

    Returns
    -------
    list of dict
        The table's rows, in the order of ``logs``.
    """
    from impedance_pbd._io import atomic_write_text, check_out_dir, to_jsonable

    out = check_out_dir(args.out, [str(p) for p in logs])
    names = folder_names(logs)
    ns = {k: v for k, v in vars(args).items() if k not in ("log", "out", "func")}
    n = min(len(logs), workers or os.cpu_count() or 1)
    jobs = [(str(p), str(out / name)) for p, name in zip(logs, names, strict=True)]
    print(f"fleet: {len(logs)} logs on {n} worker(s) -> {out}/<log>/", flush=True)
    results: list[dict[str, Any] | None] = [None] * len(jobs)
    if n <= 1:
        for i, (lg, o) in enumerate(jobs):
            res = _run_one(handler, ns, lg, o)
            results[i] = res
            _say(res)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn")) as ex:
            futs = {ex.submit(_run_one, handler, ns, lg, o): i for i, (lg, o) in enumerate(jobs)}
            for f in as_completed(futs):
                res = f.result()
                results[futs[f]] = res
                _say(res)
    done = cast(list[dict[str, Any]], results)  # every slot filled above
    rows = [_row(r, name) for r, name in zip(done, names, strict=True)]
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "fleet.csv", ",".join(FLEET_COLUMNS) + "\n" + "".join(
        ",".join(_csv_cell(r[c]) for c in FLEET_COLUMNS) + "\n" for r in rows))
    atomic_write_text(out / "fleet.json", json.dumps(to_jsonable(
        {"format": "impedance-pbd fleet", "version": 1, "logs": rows}), sort_keys=True,
        indent=1) + "\n")
    print(f"wrote {out / 'fleet.csv'} ({len(rows)} logs)", flush=True)
    return rows


def _say(res: dict[str, Any]) -> None:
    if res["status"] == 0:
        print(f"  {res['log']}: done -> {res['out']}", flush=True)
    else:
        print(f"  {res['log']}: failed: {res['error']}", flush=True)


def fleet_dispatch(args: argparse.Namespace, handler) -> int | None:
    """For a command whose ``LOG`` takes several values: run a fleet, or prepare one log.

    With one log file ``args.log`` becomes that path and ``None`` is returned
    (the command runs as before); with several logs or a directory the fleet
    runs and its exit status is returned (2, with one error line, when a log
    failed).

    Parameters
    ----------
    args : argparse.Namespace
        ``args.log`` a list of paths; ``args.workers`` optional.
    handler : callable
        The single-log command.
    """
    paths = args.log if isinstance(args.log, list) else [args.log]
    if len(paths) == 1 and not (Path(paths[0]).is_dir() and not _is_bag_dir(Path(paths[0]))):
        args.log = paths[0]
        return None
    logs = expand_logs(paths)
    rows = run_fleet(args, handler, logs, getattr(args, "workers", None))
    bad = [r for r in rows if r["status"] != 0]
    if bad:
        raise InputError(f"{len(bad)} of {len(rows)} logs failed (first: {bad[0]['log']}: "
                         f"{bad[0]['error']}); see {Path(args.out) / 'fleet.csv'}")
    return 0
