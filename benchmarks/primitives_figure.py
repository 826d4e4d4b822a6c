"""Plans that generalise (issue 14, part 4): measured table and docs/primitives_generalise.png.

The built-in wipe task replayed through its movement primitives from starts
5 cm away and on the surface moved -3..+3 cm in its plane (x), against the
nominal replay; errors as in summary.json (tangential position error and
normal force error, RMS over the contact and in the steady window).

    python benchmarks/primitives_figure.py [--out docs/primitives_generalise.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impedance_pbd.pipeline import demonstrate, load_task, plan_from_log, replay_task
from impedance_pbd.pipeline._primitives import generalised_replay

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "primitives_generalise.png"))
    args = ap.parse_args()
    task = load_task("wipe-laboratory")
    log = demonstrate(task).log
    _, plan = plan_from_log(task, log)
    nom = replay_task(task, plan, log)[0][0]
    e0 = nom.evaluation

    def row(label, ev):
        pe, fe = ev.position_error, ev.force_error
        p0, f0 = e0.position_error, e0.force_error
        print(f"{label:34s} tangential steady {pe.steady * 1e3:.3f} mm "
              f"({pe.steady / p0.steady - 1:+.1%}), rms {pe.rms * 1e3:.3f} mm "
              f"({pe.rms / p0.rms - 1:+.1%}); force steady {fe.steady:.3f} N "
              f"({fe.steady / f0.steady - 1:+.1%}), rms {fe.rms:.3f} N "
              f"({fe.rms / f0.rms - 1:+.1%}); losses {ev.contact_losses}")

    row("nominal", e0)
    shown = None
    for off in ((0.05, 0, 0), (-0.05, 0, 0), (0, 0, 0.05), (0.03, 0, 0.04)):
        for sx in (-0.03, -0.02, 0.0, 0.02, 0.03):
            shift = np.array([sx, 0.0, 0.0])
            r = generalised_replay(task, log, plan.setpoint[0] + shift + np.array(off), shift)
            row(f"start {off} m, shift {sx:+.2f} m", r["replays"][0].evaluation)
            if off == (0.05, 0, 0) and sx == -0.03:
                shown = (off, sx, r)
    off, sx, r = shown
    fig = Figure(figsize=(11, 7), layout="constrained")
    ax = fig.subplot_mosaic([["path", "path"], ["tan", "force"]])
    sim_n, sim_g = nom.sim, r["replays"][0].sim
    a = ax["path"]
    a.plot(log.position[:, 0], log.position[:, 2], color="0.6", lw=1, label="demonstration")
    a.plot(sim_n.x[:, 0], sim_n.x[:, 2], lw=1, label="nominal replay")
    a.plot(r["log"].position[:, 0], r["log"].position[:, 2], "--", color="0.3", lw=1,
           label="adapted reference (primitives)")
    a.plot(sim_g.x[:, 0], sim_g.x[:, 2], lw=1,
           label=f"replay from start +{off} m, surface moved {sx * 1e2:+.0f} cm")
    a.set(xlabel="x (m)", ylabel="z (m)", title="wipe-laboratory: one demonstration, replayed "
                                                "from another start on a moved surface")
    a.legend(fontsize=7)
    n = np.asarray(task.environment.normal, float)
    for sim, lab, ref in ((sim_n, "nominal", log), (sim_g, "generalised", r["log"])):
        m = min(sim.t.size, ref.t.size)
        dx = sim.x[:m] - ref.position[:m]
        dx = dx - np.outer(dx @ n, n)
        dx[:, 1] = 0.0  # uncontrolled axis of the planar arm
        ax["tan"].plot(sim.t[:m], 1e3 * np.linalg.norm(dx, axis=1), lw=1, label=lab)
        ax["force"].plot(sim.t, -(sim.force @ n), lw=1, label=lab)
    ax["force"].plot(log.t, -(log.force @ n), color="0.6", lw=1, label="demonstrated")
    ax["tan"].set(xlabel="t (s)", ylabel="|error along the surface| (mm)", ylim=(0, 5),
                  title="tangential error (against each one's reference)")
    ax["force"].set(xlabel="t (s)", ylabel="normal force (N)", title="normal force")
    ax["tan"].legend(fontsize=7)
    ax["force"].legend(fontsize=7)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
