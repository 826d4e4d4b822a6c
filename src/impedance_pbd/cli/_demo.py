"""``impedance-pbd demo``: demonstrate, identify, design, replay, evaluate, report."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["register", "run_demo", "write_task_outputs"]

DEFAULT_TASK = "wipe-laboratory"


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
    p.set_defaults(func=run_demo)


def _progress(start: float):
    def say(msg: str) -> None:
        print(f"[{time.perf_counter() - start:6.1f} s] {msg}", flush=True)

    return say


def write_task_outputs(result, stage: Path, say) -> dict:
    """Write summary.json, report.html, identification.json, the log and the plan."""
    from impedance_pbd._io import write_json
    from impedance_pbd.logs import write_log
    from impedance_pbd.pipeline import summarize
    from impedance_pbd.report._pipeline_figures import write_pipeline_report

    summary = summarize(result)
    say("writing the plan, the log and identification.json")
    result.plan.write(stage)
    write_log(result.log, stage / "demonstration.csv")
    write_json(stage / "identification.json", result.identification.to_dict())
    say("writing figures and report.html")
    write_pipeline_report(result, summary, stage)
    write_json(stage / "summary.json", summary)
    return summary


def _print_summary(summary: dict, out: Path) -> None:
    for name, ev in summary["replays"].items():
        print(f"  {name:>9}: force error steady {ev['force_error']['steady']:.3g} N, "
              f"max {ev['force_error']['max']:.3g} N; tangential error max "
              f"{1e3 * ev['position_error']['max']:.3g} mm; impact "
              f"{ev['impact']['peak']:.3g} N; contact losses {ev['contact_losses']}")
    for w in summary["warnings"]:
        print(f"impedance-pbd: warning: {w}", file=sys.stderr)
    print(f"report: {out / 'report.html'}")


def run_demo(args: argparse.Namespace) -> int:
    from impedance_pbd._io import check_out_dir, staged_dir
    from impedance_pbd.pipeline import load_task, run_task

    check_out_dir(args.out, [args.scenario])
    start = time.perf_counter()
    say = _progress(start)
    task = load_task(args.scenario)
    say(f"task {task.name}: {task.task.description}")
    out = Path(args.out)
    with staged_dir(out, [args.scenario]) as stage:
        result = run_task(task, progress=say)
        summary = write_task_outputs(result, stage, say)
    say("done")
    _print_summary(summary, out)
    return 0
