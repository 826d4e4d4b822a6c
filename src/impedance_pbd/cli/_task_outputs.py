"""What the task commands (``demo``, ``replay``) write and print, in one place."""

from __future__ import annotations

import logging
from pathlib import Path

from impedance_pbd.cli._output import Stages, ensure_configured

__all__ = ["progress", "write_task_outputs", "print_summary"]

_log = logging.getLogger("impedance_pbd.cli")


def progress(start: float) -> Stages:
    """A stage-line callback without a bar (``[  1.2 s] message``), timed from ``start``."""
    ensure_configured()
    stages = Stages()
    stages.start = start
    return stages


def write_task_outputs(result, stage: Path, say, interactive: bool = True,
                       extra: dict | None = None,
                       static_figures: bool | None = None, drawing=None) -> dict:
    """Write summary.json, report.html, identification.json, the log and the plan.

    ``extra`` (JSON-able) is added to summary.json (e.g. ``friction_compensation``);
    ``static_figures``, ``drawing``: see
    :func:`~impedance_pbd.report.write_pipeline_report`. The plan, the log and
    identification.json are written while the PNG workers draw.
    """
    from impedance_pbd._io import write_json
    from impedance_pbd.logs import write_log
    from impedance_pbd.pipeline import summarize
    from impedance_pbd.report._pipeline_figures import write_pipeline_report

    summary = summarize(result)
    summary.update(extra or {})

    def plan_log_identification() -> None:  # while the figure workers draw
        say("writing the plan, the log and identification.json (figures being drawn)")
        result.plan.write(stage)
        write_log(result.log, stage / "demonstration.csv")
        write_json(stage / "identification.json", result.identification.to_dict())
        say("writing figures and report.html")

    write_pipeline_report(result, summary, stage, interactive=interactive,
                          static_figures=static_figures, while_drawing=plan_log_identification,
                          drawing=drawing)
    write_json(stage / "summary.json", summary)
    return summary


def print_summary(summary: dict, out: Path) -> None:
    """The replay figures and the warnings of a task summary, one line each."""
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
