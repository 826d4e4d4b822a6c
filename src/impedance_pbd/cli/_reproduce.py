"""``impedance-pbd reproduce [NAME ...] --out DIR``: the thesis's simulations.

For every named built-in thesis scenario (default: all of them) writes
``DIR/NAME/result.json`` (each figure the thesis reports beside the obtained
one, with units, criterion and verdict) and the PNG figures laid out like the
thesis's (``fig_5_9.png`` ...).  ``--data csv|parquet`` also writes the
simulated time series.  Outputs are staged and moved into place only when
complete.  Exit status 0 when every criterion holds, 1 otherwise.
"""

from __future__ import annotations

import argparse
import logging
import math

from impedance_pbd.cli._output import add_output_options, configure, iterate

__all__ = ["register", "run"]

_log = logging.getLogger("impedance_pbd.cli")


def register(subparsers) -> None:
    """Add the ``reproduce`` command (cheap: the scenarios are imported by the handler)."""
    p = subparsers.add_parser(
        "reproduce",
        help="run the thesis's simulations (sections 5.1, 5.2) and compare with its figures",
        description="Reproduce the thesis's simulation results. Scenarios: the built-in "
                    "thesis-5.1 and thesis-5.2-* scenarios ('impedance-pbd scenarios list').",
    )
    p.add_argument("names", nargs="*", metavar="NAME",
                   help="thesis scenarios to run (default: all)")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.add_argument("--data", choices=("none", "csv", "parquet"), default="none",
                   help="also write the simulated time series (default: none)")
    p.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the scenarios and write the outputs."""
    from impedance_pbd._io import check_out_dir, staged_dir, write_json
    from impedance_pbd.errors import InputError
    from impedance_pbd.thesis._reproduce import THESIS_SCENARIOS, reproduce

    check_out_dir(args.out)
    configure(args)
    names = list(args.names) or list(THESIS_SCENARIOS)
    bad = [n for n in names if n not in THESIS_SCENARIOS]
    if bad:
        raise InputError(f"NAME: unknown thesis scenario {bad[0]!r}; expected one of "
                         f"{list(THESIS_SCENARIOS)}")
    all_ok = True
    with staged_dir(args.out) as stage:
        for name in iterate(names, "reproduce", total=len(names), quiet=args.quiet):
            _log.info("%s: simulating ...", name)
            rep = reproduce(name)
            d = stage / name
            d.mkdir(parents=True, exist_ok=True)
            files = []
            if not args.no_figures:
                from impedance_pbd.report._sim_figures import write_reproduction_figures

                files = [p.name for p in write_reproduction_figures(rep, d)]
            if args.data != "none":
                for label, sim in rep.runs.items():
                    fn = f"{label}.{args.data}"
                    (sim.to_csv if args.data == "csv" else sim.to_parquet)(d / fn)
                    files.append(fn)
            summary = dict(rep.summary)
            summary["files"] = sorted(files)
            write_json(d / "result.json", summary)
            all_ok &= bool(rep.summary["passed"])
            for key, q in rep.summary["quantities"].items():
                if "thesis" in q or "ok" in q:
                    verdict = (f"  {q['verdict']}" if "verdict" in q
                               else "" if "ok" not in q else ("  ok" if q["ok"] else "  FAILED"))
                    if verdict == "  fails":
                        verdict = "  FAILS"
                    unit = _unit(q["unit"])
                    th = q.get("thesis")
                    thesis = ("" if th is None else f" (thesis {_fmt(th)})" if isinstance(th, str)
                              else f" (thesis {_fmt(th)}{unit})")
                    _log.info("  %s: %s%s%s%s", key, _fmt(q["obtained"]), unit, thesis, verdict)
    _log.info("wrote %s: %s", args.out, ", ".join(names))
    return 0 if all_ok else 1


def _unit(unit: str) -> str:
    """`` unit`` for printing; nothing for a dimensionless count ("-", "")."""
    return "" if unit in ("", "-", "1") else f" {unit}"


def _fmt(v) -> str:
    """Numbers with 6 significant digits, never a negative zero ("-0")."""
    if hasattr(v, "tolist"):  # numpy scalars and arrays
        v = v.tolist()
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        txt = f"{v:.6g}"
        return "0" if float(txt) == 0.0 else txt
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)
