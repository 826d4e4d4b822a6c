"""The HTML page of a robustness sweep (``DIR/sweep.html``), like the demo's report."""

from __future__ import annotations

import os
from pathlib import Path

from impedance_pbd.report._html import HtmlReport, figure_to_png
from impedance_pbd.report._sweep_figures import (
    SWEEP_METRICS,
    plot_gain_settings,
    plot_sweep_heatmaps,
)

__all__ = ["write_sweep_report"]


def write_sweep_report(result, summary: dict, criteria, out_dir: str | os.PathLike
                       ) -> list[Path]:
    """Write the heat maps (``figures/sweep_<metric>.png``) and ``sweep.html``.

    Parameters
    ----------
    result : SweepResult
    summary : dict
        ``sweep.json``.
    criteria : Criteria
    out_dir : str or path-like

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    rep = HtmlReport(f"Robustness sweep: {summary['task']}")
    rep.section("Summary")
    reg = summary["region"]
    rep.paragraph(f"Input {summary['source']}, {summary['points']} replays "
                  f"({summary['sampling']}), {summary['failed_points']} failed.  The task "
                  f"holds ({summary['criteria_text']}) on {reg['holds_fraction'] * 100:.0f} % "
                  f"of the {reg['surfaces']} swept surfaces at the nominal gains.")
    if summary["what_to_change"]:
        rep.paragraph(f"What to change: {summary['what_to_change']}.")
    rows = []
    for name, d in reg["variables"].items():
        hr = d["holding_range"]
        tn = d.get("through_nominal")
        rows.append([name, d["unit"], d["nominal"], f"{d['swept'][0]:g} .. {d['swept'][1]:g}",
                     "none" if hr is None else f"{hr[0]:g} .. {hr[1]:g}",
                     "-" if "through_nominal" not in d else
                     ("fails at the nominal" if tn is None else f"{tn[0]:g} .. {tn[1]:g}")])
    if rows:
        rep.table(rows, ["variable", "unit", "nominal", "swept", "holding values",
                         "holds through the nominal"])
    written = []
    rep.section("Heat maps")
    for metric, (title, _u, _s) in SWEEP_METRICS.items():
        fig = plot_sweep_heatmaps(result, metric)
        p = figure_to_png(fig, out / "figures" / f"sweep_{metric}.png")
        written.append(p)
        rep.figure(p, f"{title}; the star marks the nominal surface")
    if summary["gain_settings"] and len(summary["gain_settings"]) > 1:
        rep.section("Gain settings")
        p = figure_to_png(plot_gain_settings(summary), out / "figures" / "sweep_gains.png")
        written.append(p)
        rep.figure(p, "share of the swept surfaces on which each gain setting holds")
    if summary["failures"]:
        rep.section("Failed points")
        rep.table([[f["point"], f["error"]] for f in summary["failures"]], ["point", "error"])
    written.append(rep.write(out / "sweep.html"))
    return written
