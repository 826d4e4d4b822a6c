"""``impedance-pbd demo``: demonstrate, identify, design, replay, evaluate, report."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from impedance_pbd.cli._output import Stages, add_output_options, compile_notice, configure
from impedance_pbd.cli._task_outputs import print_summary, write_task_outputs

__all__ = ["register", "run"]

DEFAULT_TASK = "wipe-laboratory"

_log = logging.getLogger("impedance_pbd.cli")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo", help="run the whole programming-by-demonstration pipeline on a task",
        description="Simulate a kinesthetic demonstration, identify the contact impedance, "
                    "design the replay plan, replay it on the demonstrated and on perturbed "
                    "surfaces and write report.html, summary.json, the log and the plan.")
    p.add_argument("--out", default="impedance-pbd-demo", metavar="DIR",
                   help="output directory (default: %(default)s)")
    p.add_argument("--scenario", default=DEFAULT_TASK, metavar="NAME|FILE",
                   help="built-in task name or task TOML file (default: %(default)s; "
                        "built-in: see 'impedance-pbd scenarios')")
    p.add_argument("--no-interactive", action="store_true",
                   help="leave the interactive (plotly) figures out of report.html "
                        "(about 4.7 MB smaller; default: include them); the report then "
                        "shows the PNG versions of the demonstration and the replays")
    p.add_argument("--static-figures", action="store_true",
                   help="also draw the PNG versions of the interactive figures (the "
                        "demonstration and each replay) into figures/ and the report "
                        "(default: only with --no-interactive; about a third of the "
                        "drawing time)")
    p.add_argument("--friction-compensation", action="store_true",
                   help="identify the friction along the surface and replay the plan whose "
                        "setpoints lead by the drag; summary.json's friction_compensation gives "
                        "the nominal replay's errors with and without it (beyond the thesis)")
    p.add_argument("--urdf", metavar="FILE", help="3-D tasks: run on this serial arm's URDF "
                   "instead of the task's (with --ee-frame)")
    p.add_argument("--ee-frame", metavar="NAME", help="end-effector frame of --urdf")
    add_output_options(p)
    p.set_defaults(func=run)


def _n_stages(task) -> int:
    """Stage lines of run_task + write_task_outputs: demonstration, identification,
    one replay per surface, outputs, figures, done."""
    from impedance_pbd.pipeline._build import perturbed

    return 2 + len(perturbed(task)) + 3


def run(args: argparse.Namespace) -> int:
    """Run the task, write its outputs, print the figures."""
    from impedance_pbd._io import check_out_dir, staged_dir
    from impedance_pbd.pipeline import load_task, run_task

    check_out_dir(args.out, [args.scenario])  # before any work (also --out '')
    configure(args)
    start = time.perf_counter()
    task = load_task(args.scenario)
    if getattr(task, "is_arm", False) or args.urdf or args.ee_frame:
        from impedance_pbd.pipeline._arm_task import run_arm_demo

        return run_arm_demo(args, task, start)
    with Stages(_n_stages(task), quiet=args.quiet) as say:
        say.start = start
        say(f"task {task.name}: {task.task.description}")
        compile_notice()
        out = Path(args.out)
        with staged_dir(out, [args.scenario]) as stage:
            from impedance_pbd.report._pipeline_figures import FigureDrawing

            extra = None
            # the identification figures are drawn in workers while the replays run
            drawing = FigureDrawing()
            try:
                if args.friction_compensation:
                    from impedance_pbd.pipeline._friction import (
                        run_task_with_friction_compensation,
                    )

                    result, fc = run_task_with_friction_compensation(task, progress=say)
                    extra = {"friction_compensation": fc}
                else:
                    result = run_task(task, progress=say, on_identified=drawing.start)
                summary = write_task_outputs(result, stage, say,
                                             interactive=not args.no_interactive, extra=extra,
                                             static_figures=args.static_figures or None,
                                             drawing=drawing)
            finally:
                drawing.close()
        say("done")
    for k, v in result.timings.items():
        _log.debug("time %s: %.2f s", k, v)
    print_summary(summary, out)
    return 0
