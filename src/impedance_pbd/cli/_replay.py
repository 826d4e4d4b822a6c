"""``impedance-pbd replay``: replay a recorded demonstration in simulation."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from impedance_pbd.cli._output import add_output_options, configure
from impedance_pbd.cli._source import add_source_options

__all__ = ["register"]

_log = logging.getLogger("impedance_pbd.cli")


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
    p.add_argument("--start", type=_vector("--start"), default=None, metavar="X,Y,Z",
                   help="replay from this start point (m, base frame) through the plan's movement "
                        "primitives, without a new demonstration (beyond the thesis)")
    p.add_argument("--shift", type=_vector("--shift"), default=None, metavar="DX,DY,DZ",
                   help="replay on the task's surface moved by this offset (m), the plan moved "
                        "with it through its movement primitives; the replay is compared with "
                        "the demonstration moved likewise")
    p.add_argument("--friction-compensation", action="store_true",
                   help="replay the plan whose setpoints lead by the identified friction drag "
                        "(see 'plan --friction-compensation'); summary.json's "
                        "friction_compensation gives the tangential and force errors on the "
                        "nominal surface (moved with --shift) with and without it")
    add_source_options(p)
    add_output_options(p)
    p.set_defaults(func=run)


def _vector(option: str):
    def conv(text: str):
        import math

        parts = text.split(",")
        try:
            v = [float(x) for x in parts]
        except ValueError:
            v = []
        if len(v) != 3 or not all(math.isfinite(x) for x in v):
            raise argparse.ArgumentTypeError(
                f"{option}: expected three numbers X,Y,Z in m, got {text!r}")
        return v

    return conv


def run(args: argparse.Namespace) -> int:
    from impedance_pbd._io import check_out_dir, staged_dir
    from impedance_pbd.cli._source import read_source, source_inputs
    from impedance_pbd.cli._task_outputs import print_summary, progress, write_task_outputs
    from impedance_pbd.pipeline import (
        TaskResult,
        load_task,
        plan_from_log,
        replay_task,
    )
    from impedance_pbd.pipeline._build import task_environment, task_robot
    from impedance_pbd.pipeline._evaluate import replay_cross_checks, surface_cross_check
    from impedance_pbd.pipeline._replay import check_plan_reach

    check_out_dir(args.out, [*source_inputs(args), args.scenario])  # SOURCE, --profile, URDF
    configure(args)
    say = progress(time.perf_counter())
    task = load_task(args.scenario)
    log, _report = read_source(args)  # any source, the force sign and sensor options applied
    say(f"read {log.n_samples} samples from {args.log}; identifying")
    extra = None
    if args.start is not None or args.shift is not None:
        import numpy as np

        from impedance_pbd.pipeline._primitives import generalised_replay

        say("generalising the plan through its movement primitives"
            + (f"; start {args.start} m" if args.start is not None else "")
            + (f"; surface moved by {args.shift} m" if args.shift is not None else ""))
        start = None if args.start is None else np.array(args.start)
        shift = None if args.shift is None else np.array(args.shift)
        g = generalised_replay(task, log, start, shift, say,
                               friction_compensation=args.friction_compensation)
        if args.friction_compensation:  # the same generalisation of the thesis's plan
            from dataclasses import replace

            from impedance_pbd.pipeline._friction import compensation_report

            say("generalised replay without friction compensation (for comparison)")
            g0 = generalised_replay(replace(task, perturbation=()), log, start, shift)
            extra = {"friction_compensation": compensation_report(
                g["identification"], g["generalised_plan"], g["replays"][0].evaluation,
                g0["replays"][0].evaluation)}
        ident, plan, task, log = g["identification"], g["generalised_plan"], g["task"], g["log"]
        env = task_environment(task)
        checks = surface_cross_check(plan.contacts, env.plane.point, env.plane.normal)
        replays, warnings = g["replays"], g["warnings"]
    elif args.friction_compensation:
        from impedance_pbd.pipeline._friction import friction_compensated_replay

        g = friction_compensated_replay(task, log, say)
        ident, plan, replays, warnings = (g["identification"], g["plan"], g["replays"],
                                          g["warnings"])
        env = task_environment(task)
        checks = surface_cross_check(plan.contacts, env.plane.point, env.plane.normal)
        extra = {"friction_compensation": g["friction_compensation"]}
    else:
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
    with staged_dir(out, [*source_inputs(args), args.scenario]) as stage:
        summary = write_task_outputs(result, stage, say, extra=extra)
    print_summary(summary, out)
    return 0
