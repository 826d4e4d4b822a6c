"""``impedance-pbd plan``: a replay plan from a recorded demonstration log."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from impedance_pbd.cli._source import add_source_options

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="identify a recorded log and write its replay plan",
        description="Read a demonstration log (t,x,y,z,fx,fy,fz), identify its contact "
                    "impedance and write plan.csv, plan.json and identification.json for a "
                    "Cartesian impedance controller.  Identification, design and gain "
                    "settings come from a task scenario (its [identification], [design] and "
                    "[replay] tables).")
    p.add_argument("log", metavar="SOURCE",
                   help="CSV, CSV.gz or Parquet demonstration log, or a recording (.bag, .mcap, "
                        "ROS 2 bag directory, .h5; see the source options)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--scenario", default="wipe-laboratory", metavar="NAME|FILE",
                   help="task scenario with the settings (default: %(default)s)")
    add_source_options(p)
    p.set_defaults(func=run_plan)


def run_plan(args: argparse.Namespace) -> int:
    from impedance_pbd._io import check_out_dir, staged_dir, write_json
    from impedance_pbd.cli._source import read_source
    from impedance_pbd.pipeline import load_task, plan_from_log
    from impedance_pbd.pipeline._build import task_robot
    from impedance_pbd.pipeline._replay import check_plan_reach

    check_out_dir(args.out, [args.log, args.scenario])
    task = load_task(args.scenario)
    log, _report = read_source(args)  # any source, the force sign and sensor options applied
    print(f"read {log.n_samples} samples ({log.duration:.3g} s) from {args.log}", flush=True)
    ident, plan = plan_from_log(task, log)
    for w in ident.warnings:
        print(f"impedance-pbd: warning: {w}", file=sys.stderr, flush=True)
    check_plan_reach(plan, task_robot(task), args.log)  # the same check as 'replay'
    with staged_dir(Path(args.out), [args.log, args.scenario]) as stage:
        plan.write(stage)
        write_json(stage / "identification.json", ident.to_dict())
    for c in plan.contacts:
        print(f"constrained phase {c['start']:.3f}-{c['end']:.3f} s, normal "
              f"{[round(float(v), 4) for v in c['normal']]}")
    print(f"wrote {Path(args.out) / 'plan.csv'} ({plan.t.size} samples at "
          f"{1.0 / plan.sample_time:.0f} Hz)")
    return 0
