"""``impedance-pbd replay``: replay a recorded demonstration in simulation."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from impedance_pbd.cli._source import add_source_options

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "replay", help="replay a recorded demonstration log in simulation",
        description="Identify a recorded log, design its plan and replay it on the arm and "
                    "the surfaces (nominal and perturbed) of a task scenario; writes the "
                    "same outputs as 'demo'.")
    p.add_argument("log", metavar="SOURCE",
                   help="CSV, CSV.gz or Parquet demonstration log, or a recording (.bag, .mcap, "
                        "ROS 2 bag directory, .h5; see the source options)")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE",
                   help="task scenario: arm, surface, perturbations and settings")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_source_options(p)
    p.set_defaults(func=run_replay)


def run_replay(args: argparse.Namespace) -> int:
    from impedance_pbd._io import check_out_dir, staged_dir
    from impedance_pbd.cli._demo import _print_summary, _progress, write_task_outputs
    from impedance_pbd.cli._source import read_source
    from impedance_pbd.pipeline import (
        TaskResult,
        load_task,
        plan_from_log,
        replay_task,
    )
    from impedance_pbd.pipeline._build import task_environment, task_robot
    from impedance_pbd.pipeline._evaluate import replay_cross_checks, surface_cross_check
    from impedance_pbd.pipeline._replay import check_plan_reach

    check_out_dir(args.out, [args.log, args.scenario])
    say = _progress(time.perf_counter())
    task = load_task(args.scenario)
    log, _report = read_source(args)  # any source, the force sign and sensor options applied
    say(f"read {log.n_samples} samples from {args.log}; identifying")
    ident, plan = plan_from_log(task, log)
    robot = task_robot(task)
    check_plan_reach(plan, robot, args.log)  # before simulating (the same check as 'plan')
    env = task_environment(task)
    checks = surface_cross_check(plan.contacts, env.plane.point, env.plane.normal)
    replays, warnings = replay_task(task, plan, log, say)
    replays, more = replay_cross_checks(plan, replays)
    warnings = list(log.notes) + list(ident.warnings) + checks + more + list(warnings)
    result = TaskResult(task=task, demonstration=None, log=log, identification=ident,
                        plan=plan, replays=replays, warnings=warnings)
    out = Path(args.out)
    with staged_dir(out, [args.log, args.scenario]) as stage:
        summary = write_task_outputs(result, stage, say)
    _print_summary(summary, out)
    return 0
