"""``impedance-pbd convert SOURCE --out LOG``: any source to the canonical log, with a report.

Reads SOURCE with the source options (:mod:`impedance_pbd.cli._source`) and
writes the canonical log ``LOG`` (``.csv``, ``.csv.gz`` or ``.parquet``:
``t,x,y,z,fx,fy,fz`` and, when the source has them, ``qx,qy,qz,qw`` and
``tx,ty,tz``), the conversion report ``LOG_STEM.report.json`` beside it (what
was read, rates, jitter, gaps, frames, bias and tool weight removed) and, with
``--save-profile FILE``, the options as a reusable TOML log profile.  The
report is also printed.  Nothing is written on bad input.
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
    p.add_argument("--out", metavar="LOG", required=True,
                   help="canonical log to write (.csv, .csv.gz, .parquet)")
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
