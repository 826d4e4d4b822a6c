"""Plans that generalise (issue 14, part 4): measured table and docs/primitives_generalise.png.

The built-in wipe task replayed through its movement primitives from starts
5 cm away and on the surface moved -3..+3 cm in its plane (x), against the
nominal replay, with the constrained setpoints re-solved for the moved posture
(the default) and only translated; errors as in summary.json (tangential
position error and normal force error, RMS over the contact and in the steady
window).

    python benchmarks/primitives_figure.py [--out docs/primitives_generalise.png] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impedance_pbd.pipeline import demonstrate, load_task, plan_from_log, replay_task
from impedance_pbd.pipeline._primitives import generalised_replay

ROOT = Path(__file__).resolve().parents[1]


STARTS = ((0.05, 0, 0), (-0.05, 0, 0), (0, 0, 0.05), (0.03, 0, 0.04))  # offsets, m


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "primitives_generalise.png"))
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    args = ap.parse_args()
    # the nominal surface only (the criterion compares nominal replays)
    task = replace(load_task("wipe-laboratory"), perturbation=())
    log = demonstrate(task).log
    _, plan = plan_from_log(task, log)
    nom = replay_task(task, plan, log)[0][0]
    e0 = nom.evaluation
    p0, f0 = e0.position_error, e0.force_error
    keys = ("tangential_steady", "tangential_rms", "force_steady", "force_rms")
    fig_out: dict = {"benchmark": "primitives-generalise",
                     "starts_offset_m": [list(off) for off in STARTS],
                     "nominal": {"tangential_steady_m": float(p0.steady),
                                 "tangential_rms_m": float(p0.rms),
                                 "force_steady_N": float(f0.steady), "force_rms_N": float(f0.rms)},
                     "relative_to_nominal": {}}
    print(f"nominal: tangential steady {p0.steady * 1e3:.3f} mm, rms {p0.rms * 1e3:.3f} mm; "
          f"force steady {f0.steady:.3f} N, rms {f0.rms:.3f} N")

    def rel(ev):
        pe, fe = ev.position_error, ev.force_error
        return (pe.steady / p0.steady - 1, pe.rms / p0.rms - 1, fe.steady / f0.steady - 1,
                fe.rms / f0.rms - 1, ev.contact_losses)

    shown = {}
    for repose in (True, False):
        how = "re-solved for the posture" if repose else "translated only"
        table = fig_out["relative_to_nominal"]["resolved" if repose else "translated"] = {}
        print("| surface moved along x | tangential steady / RMS | normal force steady / RMS "
              f"| contact losses |   ({how})")
        for sx in (-0.03, -0.02, 0.0, 0.02, 0.03):
            shift = np.array([sx, 0.0, 0.0])
            rows = []
            for off in STARTS:
                r = generalised_replay(task, log, plan.setpoint[0] + shift + np.array(off),
                                       shift, repose=repose)
                rows.append(rel(r["replays"][0].evaluation))
                if off == (0.05, 0, 0) and sx == 0.03:
                    shown[repose] = r
            a = np.array(rows)
            rng = [f"{lo:+.1%} … {hi:+.1%}".replace("%", " %") for lo, hi in
                   zip(a[:, :4].min(0), a[:, :4].max(0), strict=True)]
            loss = ", ".join(f"{int(v)} from {off}" for v, off in zip(a[:, 4], STARTS,
                                                                      strict=True) if v)
            table[f"{sx:+.2f}"] = {
                "surface_shift_x_m": sx,
                **{k: [float(lo), float(hi)] for k, lo, hi in
                   zip(keys, a[:, :4].min(0), a[:, :4].max(0), strict=True)},
                "contact_losses": [int(v) for v in a[:, 4]]}
            print(f"| {sx * 1e2:+.0f} cm | {rng[0]} / {rng[1]} | {rng[2]} / {rng[3]} | "
                  f"{loss or 0} |")
    r, raw = shown[True], shown[False]
    fig = Figure(figsize=(11, 7), layout="constrained")
    ax = fig.subplot_mosaic([["path", "path"], ["tan", "force"]])
    sim_n, sim_g, sim_r = nom.sim, r["replays"][0].sim, raw["replays"][0].sim
    a = ax["path"]
    a.plot(log.position[:, 0], log.position[:, 2], color="0.6", lw=1, label="demonstration")
    a.plot(sim_n.x[:, 0], sim_n.x[:, 2], lw=1, label="nominal replay")
    a.plot(r["log"].position[:, 0], r["log"].position[:, 2], "--", color="0.3", lw=1,
           label="adapted reference (primitives)")
    a.plot(sim_g.x[:, 0], sim_g.x[:, 2], lw=1,
           label="replay from a start 5 cm away (+x), surface moved +3 cm along x")
    a.set(xlabel="x (m)", ylabel="z (m)", title="wipe-laboratory: one demonstration, replayed "
                                                "from another start on a moved surface")
    a.legend(fontsize=7)
    n = np.asarray(task.environment.normal, float)
    for sim, lab, ref in ((sim_n, "nominal", log), (sim_g, "moved, re-solved for the posture",
                                                    r["log"]),
                          (sim_r, "moved, setpoints only translated", raw["log"])):
        m = min(sim.t.size, ref.t.size)
        dx = sim.x[:m] - ref.position[:m]
        dx = dx - np.outer(dx @ n, n)
        dx[:, 1] = 0.0  # uncontrolled axis of the planar arm
        ax["tan"].plot(sim.t[:m], 1e3 * np.linalg.norm(dx, axis=1), lw=1, label=lab)
        ax["force"].plot(sim.t[:m], -(sim.force[:m] - ref.force[:m]) @ n, lw=1, label=lab)
    ax["tan"].set(xlabel="t (s)", ylabel="|error along the surface| (mm)", ylim=(0, 5),
                  title="tangential error (against each one's reference)")
    ax["force"].set(xlabel="t (s)", ylabel="normal force error (N)", ylim=(-4, 6),
                    title="normal force, replay − demonstration")
    ax["tan"].legend(fontsize=7)
    ax["force"].legend(fontsize=7)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(fig_out, fh, indent=2, sort_keys=True)
            fh.write("\n")


if __name__ == "__main__":
    main()
