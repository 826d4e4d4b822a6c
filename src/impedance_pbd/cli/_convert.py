"""``impedance-pbd convert SOURCE --out LOG``: any source to the canonical log, with a report.

Reads SOURCE with the source options (:mod:`impedance_pbd.cli._source`) and
writes the canonical log ``LOG`` (``.csv``, ``.csv.gz`` or ``.parquet``:
``t,x,y,z,fx,fy,fz`` and, when the source has them, ``qx,qy,qz,qw`` and
``tx,ty,tz``), the conversion report ``LOG_STEM.report.json`` beside it (what
was read, rates, jitter, gaps, frames, bias and tool weight removed) and, with
``--save-profile FILE``, the options as a reusable TOML log profile.  The
report is also printed.  Nothing is written on bad input.

``--all`` converts every demonstration of a multi-demonstration HDF5 file
(robomimic / LeRobot style, one group per demonstration): ``--out`` is then a
directory that receives ``DEMO.csv`` (or ``--format``) and
``DEMO.report.json`` per demonstration and ``conversion.json`` (which
demonstration went where, which groups were skipped); it is written
atomically -- a failure in any demonstration leaves the directory as it was.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from impedance_pbd.cli._output import add_output_options, configure
from impedance_pbd.cli._source import add_source_options

__all__ = ["register", "report_path"]

_log = logging.getLogger("impedance_pbd.cli")


def register(subparsers) -> None:
    """Add the ``convert`` command."""
    p = subparsers.add_parser(
        "convert", help="convert a bag, MCAP, HDF5 or renamed CSV into the canonical log",
        description="Read a recording (CSV/Parquet with other names and units, ROS 1 bag, "
                    "ROS 2 bag (sqlite3 or MCAP), HDF5) and write the canonical log "
                    "t,x,y,z,fx,fy,fz (+ qx..qw, tx..tz) and a conversion report.")
    p.add_argument("log", metavar="SOURCE", help="the recording")
    p.add_argument("--out", metavar="LOG|DIR", required=True,
                   help="canonical log to write (.csv, .csv.gz, .parquet); with --all, the "
                        "directory for one log per demonstration")
    p.add_argument("--all", action="store_true", dest="all_demos",
                   help="HDF5 with several demonstrations: convert every group that holds the "
                        "--columns datasets, one log and report each, into the --out directory")
    p.add_argument("--format", choices=("csv", "csv.gz", "parquet"), default="csv",
                   help="with --all: the logs' format (default csv)")
    p.add_argument("--save-profile", metavar="FILE", default=None,
                   help="also write the source options as a TOML log profile")
    add_source_options(p)
    add_output_options(p)
    p.set_defaults(func=run)


def report_path(out: str | Path) -> Path:
    """``demo.csv`` -> ``demo.report.json`` (also for ``.csv.gz`` and ``.parquet``)."""
    out = Path(out)
    name = out.name
    for suf in (".csv.gz", ".csv", ".parquet", ".pq", ".gz"):
        if name.lower().endswith(suf):
            name = name[: -len(suf)]
            break
    return out.with_name(name + ".report.json")


def run(args: argparse.Namespace) -> int:
    import os

    from impedance_pbd._io import atomic_write_text, write_json
    from impedance_pbd.cli._source import read_source, source_options
    from impedance_pbd.errors import InputError
    from impedance_pbd.logs import log_format, profile_text, report_lines, write_log

    configure(args)
    if args.all_demos:
        return _convert_all(args)
    out = Path(args.out)
    log_format(out)  # the suffix names a format
    src = Path(args.log)
    targets = [out, report_path(out)] + ([Path(args.save_profile)] if args.save_profile else [])
    for t in targets:
        if t.exists() and t.is_dir():
            raise InputError(f"--out: {t} is a directory; expected a log file name")
        if src.exists() and t.exists() and os.path.samefile(t, src):
            raise InputError(f"--out: {t} is the source itself; choose another name")
        if src.is_dir() and src.resolve() in t.resolve().parents:
            raise InputError(f"--out: {t} lies inside the source bag directory {src}")
        if t.parent != Path("") and t.parent.exists() and not t.parent.is_dir():
            raise InputError(f"--out: {t.parent} is not a directory")
    opts = source_options(args)
    log, report = read_source(args, args.log)
    for line in report_lines(report):
        _log.info(line)
    write_log(log, out)
    write_json(report_path(out), report)
    if args.save_profile:
        atomic_write_text(args.save_profile, profile_text(opts))
    _log.info(f"wrote {out} ({log.n_samples} samples) and {report_path(out)}"
             + (f" and the profile {args.save_profile}" if args.save_profile else ""))
    return 0


def _demo_files(groups: list[str]) -> list[str]:
    """File stems for HDF5 groups: the last component when unique, else the whole path."""
    last = [g.rstrip("/").rsplit("/", 1)[-1] for g in groups]
    if len(set(last)) == len(last):
        names = last
    else:
        names = [g.strip("/").replace("/", "_") for g in groups]
    return [n if n and n not in (".", "..") else "root" for n in names]


def _convert_all(args: argparse.Namespace) -> int:
    """``convert FILE.h5 --all --out DIR``: every demonstration, staged and moved at once."""
    from impedance_pbd._io import atomic_write_text, check_out_dir, staged_dir, write_json
    from impedance_pbd.cli._source import source_inputs, source_options
    from impedance_pbd.errors import InputError, warn_input
    from impedance_pbd.logs import list_demos, profile_text, read_source, source_kind, write_log

    if source_kind(args.log) != "hdf5":
        raise InputError(f"--all: {args.log} is a {source_kind(args.log)} source; --all converts "
                         f"the demonstrations of an HDF5 file")
    if args.demo is not None:
        raise InputError("--all: converts every demonstration; give it or --demo, not both")
    inputs = source_inputs(args) + ([args.save_profile] if args.save_profile else [])
    out = check_out_dir(args.out, inputs)
    opts = source_options(args)
    wanted = set((opts.columns or {}).values())
    if not wanted:
        raise InputError(f"{args.log}: name the datasets with --columns t=...,position=...,"
                         f"force=... (relative to each demonstration's group)")
    groups, skipped = [], []
    for group, datasets in list_demos(args.log):
        have = {rel for rel, _shape in datasets}
        miss = sorted(wanted - have)
        if miss:
            skipped.append({"demo": group, "missing": miss})
        else:
            groups.append(group)
    if not groups:
        raise InputError(f"{args.log}: no group holds the datasets {', '.join(sorted(wanted))} "
                         f"(--columns)")
    for s in skipped:
        warn_input(f"{args.log}: group {s['demo']} skipped: it has no dataset "
                   f"{', '.join(s['missing'])}")
    index = {"source": str(args.log), "format": args.format, "demonstrations": [],
             "skipped": skipped}
    with staged_dir(out, inputs) as stage:
        for group, stem in zip(groups, _demo_files(groups), strict=True):
            log, report = read_source(args.log, opts.replace(demo=group))
            name = f"{stem}.{args.format}"
            write_log(log, stage / name)
            write_json(stage / f"{stem}.report.json", report)
            index["demonstrations"].append({"demo": group, "log": name,
                                            "report": f"{stem}.report.json",
                                            "samples": log.n_samples,
                                            "rate_hz": report["grid"]["rate_hz"]})
            _log.info(f"{group}: {log.n_samples} samples -> {out / name}")
        write_json(stage / "conversion.json", index)
    if args.save_profile:
        atomic_write_text(args.save_profile, profile_text(opts))
    _log.info(f"wrote {len(groups)} logs and their reports into {out}"
              + (f" ({len(skipped)} group(s) skipped)" if skipped else ""))
    return 0
