"""Figures and the HTML report of the demonstration pipeline (``impedance-pbd demo``)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from impedance_pbd.report._html import HtmlReport, figure_to_png, mpl

__all__ = ["plot_demonstration", "plot_replay", "plot_stiffness_schedule", "plot_errors",
           "write_pipeline_report"]

_COLORS = {"demo": "0.25", "replay": "tab:blue", "ref": "tab:orange"}


def _ax_names(axes) -> list[str]:
    return ["xyz"[i] for i in axes]


def _contact_lines(ax, plan) -> None:
    for c in plan.contacts:
        for tt in (c["start"], c["end"]):
            ax.axvline(tt, color="k", ls=":", lw=0.8)


def plot_demonstration(result, out_dir: str | os.PathLike) -> Path:
    """Demonstrated positions (controlled axes), hand path and normal force."""
    plt = mpl()
    log, plan = result.log, result.plan
    axes = plan.controlled_axes
    n_true = np.asarray(result.replays[0].environment.plane.normal)
    fig, ax = plt.subplots(len(axes) + 1, 1, figsize=(9, 2.2 * (len(axes) + 1)), sharex=True)
    demo = result.demonstration
    for k, a in enumerate(axes):
        ax[k].plot(log.t, log.position[:, a], color=_COLORS["demo"], lw=1, label="measured")
        if demo is not None:
            ax[k].plot(demo.hand.t, demo.hand.position[:, a], color="tab:green", lw=0.8,
                       ls="--", label="virtual hand")
        ax[k].set_ylabel(f"{'xyz'[a]} [m]")
        _contact_lines(ax[k], plan)
    ax[0].legend(loc="best", fontsize=8)
    fn = -(log.force @ n_true)
    ax[-1].plot(log.t, fn, color=_COLORS["demo"], lw=0.8)
    ax[-1].set_ylabel("normal force [N]")
    ax[-1].set_xlabel("time [s]")
    _contact_lines(ax[-1], plan)
    ax[0].set_title("Demonstration (dotted: identified constrained phase)")
    return figure_to_png(fig, Path(out_dir) / "demonstration.png")


def plot_replay(result, outcome, out_dir: str | os.PathLike) -> Path:
    """Replayed vs demonstrated positions and normal force on one surface."""
    plt = mpl()
    log, plan, sim = result.log, result.plan, outcome.sim
    axes = plan.controlled_axes
    n = np.asarray(outcome.environment.plane.normal)
    fig, ax = plt.subplots(len(axes) + 1, 1, figsize=(9, 2.2 * (len(axes) + 1)), sharex=True)
    for k, a in enumerate(axes):
        ax[k].plot(log.t, log.position[:, a], color=_COLORS["demo"], lw=1, label="demonstrated")
        ax[k].plot(sim.t, sim.x_ref[:, a], color=_COLORS["ref"], lw=0.8, ls="--",
                   label="setpoint (F.4)")
        ax[k].plot(sim.t, sim.x[:, a], color=_COLORS["replay"], lw=1, label="replayed")
        ax[k].set_ylabel(f"{'xyz'[a]} [m]")
        _contact_lines(ax[k], plan)
    ax[0].legend(loc="best", fontsize=8)
    ax[-1].plot(log.t, -(log.force @ n), color=_COLORS["demo"], lw=0.8, label="demonstrated")
    ax[-1].plot(sim.t, sim.normal_force, color=_COLORS["replay"], lw=1, label="replayed")
    if outcome.predicted_force is not None:
        ax[-1].axhline(outcome.predicted_force, color="tab:red", ls="-.", lw=0.8,
                       label="predicted (6.7)")
    ax2 = ax[-1].twinx()
    ax2.plot(sim.t, sim.phase, color="tab:purple", lw=0.6, alpha=0.6)
    ax2.set_ylabel("phase Q", color="tab:purple")
    ax2.set_ylim(-0.1, 3.0)
    ax[-1].set_ylabel("normal force [N]")
    ax[-1].set_xlabel("time [s]")
    ax[-1].legend(loc="upper right", fontsize=8)
    ax[0].set_title(f"Replay on the {outcome.perturbation.name} surface")
    return figure_to_png(fig, Path(out_dir) / f"replay_{outcome.perturbation.name}.png")


def plot_stiffness_schedule(result, out_dir: str | os.PathLike) -> Path:
    """The plan's K_x(t) entries and the replay's gain blend."""
    plt = mpl()
    plan = result.plan
    axes = plan.controlled_axes
    fig, ax = plt.subplots(2, 1, figsize=(9, 4.4), sharex=True)
    for i in axes:
        for j in axes:
            if i <= j:
                ax[0].plot(plan.t, plan.stiffness[:, i, j],
                           label=f"K_{'xyz'[i]}{'xyz'[j]}")
    ax[0].set_ylabel("planned stiffness [N/m]")
    ax[0].legend(loc="best", fontsize=8)
    sim = result.replays[0].sim
    ax[1].plot(sim.t, sim.phase, label="hysteresis Q", lw=0.8)
    ax[1].plot(sim.t, sim.gain_blend, label="gain blend (5.1)", lw=1)
    ax[1].plot(plan.t, plan.phase, label="plan phase", lw=0.8, ls="--")
    ax[1].set_ylabel("constrained-motion share")
    ax[1].set_xlabel("time [s]")
    ax[1].legend(loc="best", fontsize=8)
    for a in ax:
        _contact_lines(a, plan)
    ax[0].set_title("Stiffness schedule (F.3) and contact-transition control")
    return figure_to_png(fig, Path(out_dir) / "stiffness_schedule.png")


def plot_errors(result, out_dir: str | os.PathLike) -> Path:
    """Tangential position error and normal force error of every replay."""
    plt = mpl()
    from impedance_pbd.pipeline._design import smooth_demonstration

    log, plan = result.log, result.plan
    pos, frc = smooth_demonstration(log)
    fig, ax = plt.subplots(2, 1, figsize=(9, 4.6), sharex=True)
    for o in result.replays:
        sim = o.sim
        m = min(sim.t.size, log.t.size)
        n = np.asarray(o.environment.plane.normal)
        P_t = np.eye(3) - np.outer(n, n)
        sel = np.zeros(3)
        sel[list(plan.controlled_axes)] = 1.0
        dx = ((sim.x[:m] - pos[:m]) * sel) @ P_t.T
        ax[0].plot(sim.t[:m], 1e3 * np.linalg.norm(dx, axis=1), lw=0.8, label=o.perturbation.name)
        ax[1].plot(sim.t[:m], sim.normal_force[:m] + frc[:m] @ n, lw=0.8,
                   label=o.perturbation.name)
    ax[0].set_ylabel("tangential error [mm]")
    ax[1].set_ylabel("force error [N]")
    ax[1].set_xlabel("time [s]")
    ax[0].legend(loc="best", fontsize=8, ncol=3)
    for a in ax:
        _contact_lines(a, plan)
    ax[0].set_title("Replay errors against the demonstration")
    return figure_to_png(fig, Path(out_dir) / "errors.png")


def _fmt(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v * scale:.{digits}g}"


def write_pipeline_report(result, summary: dict, out_dir: str | os.PathLike) -> Path:
    """Write every figure into ``out_dir/figures`` and ``out_dir/report.html``."""
    from impedance_pbd.report._perception_figures import write_perception_figures

    out = Path(out_dir)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    task = result.task
    rep = HtmlReport(f"impedance-pbd demo: {task.name}")
    rep.section("Summary")
    rep.paragraph(task.task.description or task.name)
    nominal = summary["replays"].get("nominal", {})
    cs = summary["identification"]["contact_segments"]
    main = max(cs, key=lambda s: s["end"] - s["start"]) if cs else {}
    rows = [
        ["contact gained / lost (true)", _fmt(summary.get("demonstration", {}).get(
            "contact_gained")), _fmt(summary.get("demonstration", {}).get("contact_lost")), "s"],
        ["constrained phase (identified)", _fmt(main.get("start")), _fmt(main.get("end")), "s"],
        ["normal error / surface error", _fmt(main.get("normal_error_deg")),
         _fmt(main.get("surface_distance_error"), 1e3), "deg / mm"],
        ["apparent stiffness (identified / expected)", _fmt(main.get("apparent_stiffness")),
         _fmt(summary["true_surface"].get("apparent_stiffness_expected")), "N/m"],
        ["impact peak / duration (nominal replay)", _fmt(nominal.get("impact", {}).get("peak")),
         _fmt(nominal.get("impact", {}).get("duration")), "N / s"],
        ["thesis C8 impact peak / duration", "31", "0.02", "N / s"],
    ]
    rep.table(rows, ["quantity", "value", "value", "unit"])
    if result.warnings:
        rep.paragraph("Warnings: " + "; ".join(result.warnings))

    rep.section("Demonstration")
    rep.paragraph("The arm runs in zero-gravity mode while a virtual hand (a spring-damper "
                  "on the controlled axes) guides it through approach, pressing and wiping, "
                  "and retreat. The log holds what the sensors measure: Lambda(theta) from "
                  "quantised encoders and the F/T force with noise.")
    rep.figure(plot_demonstration(result, figdir), "Demonstrated positions and force.")

    rep.section("Identification")
    seg_rows = [[s["start"], s["end"], _fmt(s.get("apparent_stiffness")),
                 _fmt(s.get("apparent_stiffness_uncertainty")),
                 _fmt(s.get("environment_stiffness")),
                 _fmt(s.get("normal_error_deg")), _fmt(s.get("surface_distance_error"), 1e3)]
                for s in cs]
    rep.table(seg_rows, ["start [s]", "end [s]", "k_app [N/m]", "+- [N/m]", "k_E [N/m]",
                         "normal err [deg]", "surface err [mm]"])
    captions = {
        "force": "Measured force (thesis Fig. 5.2 style).",
        "speed": "Speed of the VSF position and the low-speed bound X_H/T_H (Fig. 5.4).",
        "bias": "Bias c: recursive (lines), batch (dash-dot), uncertainty (gray) (Fig. 5.5).",
        "stiffness": "Stiffness K (Fig. 5.6).",
        "damping": "Damping B (Fig. 5.7).",
        "mass": "Mass M (Fig. F.1).",
        "output": "Measured vs model output (Fig. 5.8).",
        "contact_directions": "Contact directions by SVD (Figs. F.25-F.27).",
    }
    for p in write_perception_figures(result.identification, figdir):
        key = next((k for k in captions if k in p.stem), None)
        rep.figure(p, captions.get(key, p.stem))

    rep.section("Plan")
    rep.paragraph("Constrained phases get K_x = k_f n n^T + k_p (I - n n^T) (F.3) and the "
                  "setpoint x_demo + n n^T F_demo / k_f (F.4), faded in at touch-down; free "
                  "phases keep the demonstrated path with the free-motion gains. Positions "
                  "are smoothed (2nd-order 20 Hz), forces (1st-order 5 Hz), both zero-phase, "
                  "then downsampled by 10 (plan.csv).")
    rep.figure(plot_stiffness_schedule(result, figdir), "Stiffness schedule and gain blend.")

    rep.section("Replays")
    ev_rows = []
    for name, ev in summary["replays"].items():
        ev_rows.append([name, _fmt(ev["position_error"]["max"], 1e3),
                        _fmt(ev["position_error"]["rms"], 1e3),
                        _fmt(ev["force_error"]["max"]), _fmt(ev["force_error"]["rms"]),
                        _fmt(ev["force_error"]["steady"]), _fmt(ev["mean_force_replay"]),
                        _fmt(ev.get("predicted_force")), _fmt(ev["impact"]["peak"]),
                        _fmt(ev["impact"]["duration"]), ev["contact_losses"]])
    rep.table(ev_rows, ["surface", "pos max [mm]", "pos rms [mm]", "force max [N]",
                        "force rms [N]", "force steady [N]", "mean force [N]",
                        "predicted (6.7) [N]", "impact [N]", "impact width [s]",
                        "contact losses"])
    rep.figure(plot_errors(result, figdir), "Tangential position and normal force errors.")
    for o in result.replays:
        rep.figure(plot_replay(result, o, figdir), f"Replay on the {o.perturbation.name} "
                   f"surface.")

    rep.section("Simulation and the thesis's experiment")
    rep.paragraph(
        "The thesis replayed this task on the real arm (C8): contact at 12.4 s with a z-force "
        "peak of about 31 N for about 0.02 s, no continuous bouncing, reasonable position "
        "tracking and poor force tracking, because the object stood about 2 cm lower than "
        "in the demonstration and the demonstrated force was noisy. The 'lowered' replay "
        "reproduces the first cause: the force drops by about k_E k_f/(k_E + k_f) times the "
        "offset, as (6.7)/(6.8) predict. The simulation has no motor friction, no "
        "transmission play and exact gravity compensation, and its encoder and force noise "
        "are models, so its errors are smaller than the experiment's; the impact peak "
        "depends on the setpoint fade-in (0 gives the thesis's literal design).")
    rows = [["C5 max x error / max force error", "3.1 mm / 3.89 N",
             f"{_fmt(nominal.get('position_error', {}).get('max'), 1e3)} mm / "
             f"{_fmt(nominal.get('force_error', {}).get('max'))} N"],
            ["C6 steady x error / force error", "1.76 mm / 1.76 N",
             f"{_fmt(nominal.get('position_error', {}).get('steady'), 1e3)} mm / "
             f"{_fmt(nominal.get('force_error', {}).get('steady'))} N"],
            ["C8 impact peak / duration", "31 N / 0.02 s",
             f"{_fmt(nominal.get('impact', {}).get('peak'))} N / "
             f"{_fmt(nominal.get('impact', {}).get('duration'))} s"]]
    rep.table(rows, ["figure", "thesis (experiment)", "this replay (nominal surface)"])
    return rep.write(out / "report.html")
