"""``impedance-pbd demo``: demonstrate, identify, design, replay, evaluate, report."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from impedance_pbd.cli._output import (
    Stages,
    add_output_options,
    compile_notice,
    configure,
    ensure_configured,
)

__all__ = ["register", "run_demo", "write_task_outputs"]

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
    add_output_options(p)
    p.set_defaults(func=run_demo)


def _progress(start: float):
    """A stage-line callback without a bar (``[  1.2 s] message``), timed from ``start``."""
    ensure_configured()
    stages = Stages()
    stages.start = start
    return stages


def write_task_outputs(result, stage: Path, say, interactive: bool = True,
                       static_figures: bool | None = None) -> dict:
    """Write summary.json, report.html, identification.json, the log and the plan
    (``static_figures``: see :func:`~impedance_pbd.report.write_pipeline_report`); the
    plan, the log and identification.json are written while the PNG workers draw."""
    from impedance_pbd._io import write_json
    from impedance_pbd.logs import write_log
    from impedance_pbd.pipeline import summarize
    from impedance_pbd.report._pipeline_figures import write_pipeline_report

    summary = summarize(result)

    def plan_log_identification() -> None:  # while the figure workers draw
        say("writing the plan, the log and identification.json (figures being drawn)")
        result.plan.write(stage)
        write_log(result.log, stage / "demonstration.csv")
        write_json(stage / "identification.json", result.identification.to_dict())
        say("writing figures and report.html")

    write_pipeline_report(result, summary, stage, interactive=interactive,
                          static_figures=static_figures, while_drawing=plan_log_identification)
    write_json(stage / "summary.json", summary)
    return summary


def _print_summary(summary: dict, out: Path) -> None:
    ensure_configured()
    for name, ev in summary["replays"].items():
        _log.info("  %9s: force error steady %.3g N, max %.3g N; tangential error max "
                  "%.3g mm; impact %.3g N; contact losses %d", name,
                  ev["force_error"]["steady"], ev["force_error"]["max"],
                  1e3 * ev["position_error"]["max"], ev["impact"]["peak"],
                  ev["contact_losses"])
    for w in summary["warnings"]:
        _log.warning("%s", w)
    _log.info("report: %s", out / "report.html")


def _n_stages(task) -> int:
    """Stage lines of run_task + write_task_outputs: demonstration, identification,
    one replay per surface, outputs, figures, done."""
    from impedance_pbd.pipeline._build import perturbed

    return 2 + len(perturbed(task)) + 3


def run_demo(args: argparse.Namespace) -> int:
    from impedance_pbd._io import check_out_dir, staged_dir
    from impedance_pbd.pipeline import load_task, run_task

    check_out_dir(args.out, [args.scenario])  # before any work (also --out '')
    configure(args)
    start = time.perf_counter()
    task = load_task(args.scenario)
    with Stages(_n_stages(task), quiet=args.quiet) as say:
        say.start = start
        say(f"task {task.name}: {task.task.description}")
        compile_notice()
        out = Path(args.out)
        with staged_dir(out, [args.scenario]) as stage:
            result = run_task(task, progress=say)
            summary = write_task_outputs(result, stage, say,
                                         interactive=not args.no_interactive,
                                         static_figures=args.static_figures or None)
        say("done")
    for k, v in result.timings.items():
        _log.debug("time %s: %.2f s", k, v)
    _print_summary(summary, out)
    return 0
