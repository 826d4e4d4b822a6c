"""``impedance-pbd simulate FILE.toml --out DIR``: run any scenario file.

Writes ``DIR/simulation.csv`` and/or ``DIR/simulation.parquet`` (the time
series, columns named in :mod:`impedance_pbd.simulation._result`),
``DIR/summary.json`` (maximum errors, final state, contact intervals) and
overview figures.  A built-in scenario name works too.  On bad input (an
unknown key, a wrong type, a non-physical value) the message names the file
and the key, nothing is written and the exit status is 2.
"""

from __future__ import annotations

import argparse
import logging

from impedance_pbd.cli._output import Stages, add_output_options, configure

__all__ = ["register", "run"]

_log = logging.getLogger("impedance_pbd.cli")


def register(subparsers) -> None:
    """Add the ``simulate`` command."""
    p = subparsers.add_parser(
        "simulate", help="simulate a scenario file (TOML)",
        description="Simulate a scenario file (see 'impedance-pbd scenarios show NAME' for "
                    "examples).")
    p.add_argument("scenario", metavar="FILE.toml", help="scenario file or built-in name")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.add_argument("--format", choices=("csv", "parquet", "both"), default="both",
                   help="time-series file format (default: both)")
    p.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    add_output_options(p)
    p.set_defaults(func=run)


def _num(v: float) -> str:
    """4 significant digits, never "-0"."""
    txt = f"{v:.4g}"
    return "0" if float(txt) == 0.0 else txt


def run(args: argparse.Namespace) -> int:
    """Load, simulate, write."""
    import numpy as np

    from impedance_pbd._geometry import AXIS_NAMES
    from impedance_pbd._io import check_out_dir, staged_dir, write_json
    from impedance_pbd.scenarios import (
        controlled_axes,
        load_scenario,
        simulate_scenario,
        summarize_simulation,
    )

    check_out_dir(args.out, [args.scenario])
    configure(args)
    sc = load_scenario(args.scenario)
    axes = controlled_axes(sc)
    n_steps = 2 + (not args.no_figures)
    with Stages(n_steps, quiet=args.quiet) as say:
        say(f"{sc.name}: simulating {sc.scenario.duration:g} s at "
            f"{sc.scenario.time_step * 1e3:g} ms ...")
        r = simulate_scenario(sc)
        with staged_dir(args.out, [args.scenario]) as stage:
            say(f"writing the time series ({args.format})")
            if args.format in ("csv", "both"):
                r.to_csv(stage / "simulation.csv")
            if args.format in ("parquet", "both"):
                r.to_parquet(stage / "simulation.parquet")
            write_json(stage / "summary.json", summarize_simulation(r, axes))
            if not args.no_figures:
                from impedance_pbd.report._sim_figures import write_result_overview

                say("drawing the figures")
                for p in write_result_overview(r, stage, axes):
                    _log.debug("wrote %s", p.name)
    idx = [AXIS_NAMES.index(a) for a in axes]
    e = np.abs(r.x - r.x_ref).max(0)[idx]
    _log.info("max |x - x_ref| on %s = [%s] mm, final force = [%s] N", ", ".join(axes),
              ", ".join(_num(1e3 * v) for v in e), ", ".join(_num(v) for v in r.force[-1]))
    _log.info("wrote %s", args.out)
    return 0
