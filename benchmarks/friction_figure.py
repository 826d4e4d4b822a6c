"""Friction-aware identification (issue 14, part 1): measured figures and the README figure.

MuJoCo's exact Coulomb friction (tests/mujoco_probe.py, the cases of
tests/test_friction.py) and the project simulator's (wipe-laboratory, mu = 0.2).
Prints, per case, the true and estimated mu (95 % interval), b_t, and k_E / the
normal angle from the linear fit and with the friction removed.

    python benchmarks/friction_figure.py [--out docs/friction_identification.png] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import mujoco_probe as mp  # noqa: E402
from test_friction import FRICTION_CASES  # noqa: E402

from impedance_pbd.perception import (  # noqa: E402
    EstimatorParams,
    friction_force,
    friction_recursive,
    identify,
    tip_velocity,
)
from impedance_pbd.pipeline import demonstrate, load_task  # noqa: E402
from impedance_pbd.pipeline._run import estimator_params, prefilter  # noqa: E402


def _angle(a, b) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(np.asarray(a) @ np.asarray(b))))))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "friction_identification.png"))
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    args = ap.parse_args()
    fig_out: dict = {"benchmark": "friction", "cases": {}, "replay": {}}
    rows = []
    tracks = {}
    for name, spec in FRICTION_CASES.items():
        log, truth = mp.simulate(spec)
        ident = identify(log, EstimatorParams(sample_time=log.sample_time), friction=True)
        (seg,) = ident.contact_segments
        rows.append((f"MuJoCo {name}", truth.mu, seg, truth.stiffness, truth.normal, log))
    task = load_task("wipe-laboratory")
    log = demonstrate(task).log
    ident = identify(prefilter(log, task.identification.prefilter_hz),
                     estimator_params(task, log.sample_time), k_f=task.design.k_f,
                     k_p=task.design.k_p, friction=True)
    seg = max(ident.contact_segments, key=lambda s: s.n_samples)
    rows.append(("simulator wipe-laboratory", task.environment.friction, seg,
                 task.environment.stiffness, np.asarray(task.environment.normal, float), log))
    print(f"{'case':32s} {'mu':>5s} {'estimate [95 %]':>26s} {'b_t':>8s} "
          f"{'k_E lin':>8s} {'k_E fric':>8s} {'k_E true':>8s} {'n lin':>6s} {'n fric':>6s}")
    for label, mu, seg, k_true, n_true, lg in rows:
        q = seg.quality["friction"]
        lo, hi = q["mu_interval"]
        fig_out["cases"][label] = {
            "mu_true": float(mu), "mu": float(q["mu"]), "mu_interval_95": [float(lo), float(hi)],
            "b_t": float(q["b_t"]), "k_E_linear": float(seg.environment_stiffness),
            "k_E_friction": float(q["environment_stiffness"]), "k_E_true": float(k_true),
            "normal_angle_linear_deg": _angle(seg.normal, n_true),
            "normal_angle_friction_deg": _angle(q["normal"], n_true)}
        print(f"{label:32s} {mu:5.2f} {q['mu']:8.4f} [{lo:.4f}, {hi:.4f}] {q['b_t']:8.3f} "
              f"{seg.environment_stiffness:8.1f} {q['environment_stiffness']:8.1f} "
              f"{k_true:8.0f} {_angle(seg.normal, n_true):5.2f}° "
              f"{_angle(q['normal'], n_true):5.2f}°")
        s0, s1 = seg.start_index, seg.end_index + 1
        tr = friction_recursive(lg.position[s0:s1], lg.force[s0:s1], q["normal"],
                                lg.sample_time, v_eps=q["v_eps"])
        tracks[label] = (lg.t[s0:s1], tr.mu, mu)

    fig = Figure(figsize=(11, 7.5), layout="constrained")
    ax = fig.subplot_mosaic([["force", "force"], ["rec", "est"]])
    label, mu, seg, _, _, lg = rows[1]  # MuJoCo mu = 0.4
    q = seg.quality["friction"]
    s0, s1 = seg.start_index, seg.end_index + 1
    n = np.asarray(q["normal"])
    v = tip_velocity(lg.position, lg.sample_time)
    f_fr = friction_force(lg.force[s0:s1], v[s0:s1], n, q["mu"], q["b_t"], q["v_eps"])
    vt = v[s0:s1] - np.outer(v[s0:s1] @ n, n)
    f_fr[np.linalg.norm(vt, axis=1) < 3e-3] = np.nan  # sticking: static friction, no model
    t = lg.t[s0:s1]
    ft = lg.force[s0:s1] - np.outer(lg.force[s0:s1] @ n, n)
    a = ax["force"]
    a.plot(t, ft[:, 0], label="measured tangential force (x)", lw=2)
    a.plot(t, f_fr[:, 0], "--",
           label=f"model mu f_n v_t/|v_t| + b_t v_t while sliding (mu = {q['mu']:.4f})")
    a.plot(t, -lg.force[s0:s1] @ n, color="0.5", lw=1, label="normal force f_n")
    a.set(xlabel="t (s)", ylabel="N", title=f"{label}: friction along the surface "
                                             f"(true mu = {mu})")
    a.legend(fontsize=8)
    a = ax["rec"]
    for lab, (tt, m, mu_t) in tracks.items():
        line, = a.plot(tt - tt[0], m, lw=1, label=lab)
        a.axhline(mu_t, color=line.get_color(), ls=":", lw=1)
    a.set(xlabel="time in contact (s)", ylabel="mu", ylim=(-0.05, 0.9),
          title="recursive mu (dotted: truth)")
    a.legend(fontsize=6)
    a = ax["est"]
    tru = [r[1] for r in rows]
    est = [r[2].quality["friction"]["mu"] for r in rows]
    a.plot([0, 0.9], [0, 0.9], color="0.6", lw=1)
    a.fill_between([0, 0.9], [-0.02, 0.88], [0.02, 0.92], color="0.9", label="±0.02")
    a.plot(tru, est, "o")
    a.set(xlabel="true mu", ylabel="estimated mu", title="batch mu per contact")
    a.legend(fontsize=8)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")

    # the plan uses it: setpoint lead f_fric / k_p, replay with and without
    from impedance_pbd.pipeline._friction import friction_compensation_effect

    r = friction_compensation_effect(task, log)
    for key in ("uncompensated", "compensated"):
        pe, fe = r[key]["position_error"], r[key]["force_error"]
        fig_out["replay"][key] = {
            "tangential_error_max_m": float(pe["max"]), "tangential_error_rms_m": float(pe["rms"]),
            "tangential_error_steady_m": float(pe["steady"]),
            "normal_force_error_rms_N": float(fe["rms"]),
            "normal_force_error_steady_N": float(fe["steady"]),
            "contact_losses": int(r[key]["contact_losses"])}
        print(f"replay {key:14s}: tangential error max {pe['max'] * 1e3:.2f} mm, rms "
              f"{pe['rms'] * 1e3:.2f} mm, steady {pe['steady'] * 1e3:.2f} mm; normal force "
              f"error rms {fe['rms']:.2f} N, steady {fe['steady']:.2f} N, "
              f"{r[key]['contact_losses']} contact losses")
    from impedance_pbd.pipeline import smooth_demonstration

    _, frc_demo = smooth_demonstration(log, task.design.position_filter_hz,
                                       task.design.force_filter_hz)
    n = np.asarray(task.environment.normal, dtype=float)
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    a, b = fig.subplots(2, 1, sharex=True)
    t0, t1 = r["contact"]
    for key in ("uncompensated", "compensated"):
        e = r["tangential_error"][key]
        a.plot(r["t"], 1e3 * np.linalg.norm(e, axis=1), lw=1,
               label=f"{key} (steady {r[key]['position_error']['steady'] * 1e3:.2f} mm)")
        sim = r["sims"][key]
        m = r["t"].size
        b.plot(r["t"], -(sim.force[:m] - frc_demo[:m]) @ n, lw=1,
               label=f"{key} (steady {r[key]['force_error']['steady']:.2f} N)")
    for ax in (a, b):
        ax.axvspan(t0, t1, color="0.93", label="constrained phase")
        ax.legend(fontsize=8)
    a.set(ylabel="|tangential error| (mm)", xlim=(t0 - 0.5, t1 + 0.5),
          title=f"wipe-laboratory replay (mu = {task.environment.friction}, identified "
                f"{r['mu']:.3f}): setpoint lead by the drag, in the plane and across it")
    b.set(xlabel="t (s)", ylabel="normal force error (N)", ylim=(-4, 6))
    out2 = str(Path(args.out).with_name("friction_compensation.png"))
    fig.savefig(out2, dpi=110)
    print(f"wrote {out2}")
    if args.json:
        fig_out["mu_identified_wipe_laboratory"] = float(r["mu"])
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(fig_out, fh, indent=2, sort_keys=True)
            fh.write("\n")


if __name__ == "__main__":
    main()
