"""Kalman velocity/acceleration vs the thesis's Tustin differences (issue 14, part 3).

Logs from the continuous local model (3.5), ``f = c + K p + B p' + M p''`` with
known ``K = 400 N/m``, ``B = 8 N s/m``, ``M = 0.5 kg`` on the identification
position ``p`` (a four-tone motion, 0.7-8.9 Hz; the real tip position is
``p - dp_v`` with the virtual finger driven by that force), then quantised to
0.01-0.1 mm with 0.05 N of white force noise.  Errors of the damping and
inertia estimates over seeds, for ``identify`` (Tustin, no prefilter: the
library default), ``identify`` after the 50 Hz prefilter (the CLI's default)
and ``identify(..., velocity="kalman")``.

    python benchmarks/kalman_benchmark.py [--seeds 12] [--out docs/kalman_velocity.png]
        [--json PATH]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import EstimatorParams, identify, virtual_soft_finger
from impedance_pbd.pipeline._run import prefilter

ROOT = Path(__file__).resolve().parents[1]
TRUTH = {"K": 400.0, "B": 8.0, "M": 0.5, "c": -8.0}
TS = 1e-3
QUANTA = (1e-5, 3e-5, 1e-4)
FORCE_NOISE = 0.05
METHODS = ("tustin", "tustin + 50 Hz prefilter", "kalman")


def model_log(quantum: float, seed: int, duration: float = 8.0) -> DemonstrationLog:
    """A log of the continuous model, quantised and noisy (always in contact)."""
    t = np.arange(0.0, duration, TS)
    amps, freqs, phases = [4e-3, 2e-3, 1e-3, 5e-4], [0.7, 2.1, 4.3, 8.9], [0.0, 1.0, 2.0, 3.0]
    w = [2 * np.pi * f for f in freqs]
    p = sum(a * np.sin(wi * t + q) for a, wi, q in zip(amps, w, phases, strict=True))
    pd = sum(a * wi * np.cos(wi * t + q) for a, wi, q in zip(amps, w, phases, strict=True))
    pdd = sum(-a * wi**2 * np.sin(wi * t + q) for a, wi, q in zip(amps, w, phases, strict=True))
    f = TRUTH["c"] + TRUTH["K"] * p + TRUTH["B"] * pd + TRUTH["M"] * pdd
    prm = EstimatorParams()
    x = p - virtual_soft_finger(f[:, None], prm.K_v, prm.B_v, TS)[:, 0]
    x = np.round(x / quantum) * quantum if quantum else x
    rng = np.random.default_rng(seed)
    pos = np.zeros((t.size, 3))
    pos[:, 2] = 0.3 + x
    frc = np.zeros((t.size, 3))
    frc[:, 2] = f + FORCE_NOISE * rng.standard_normal(t.size)
    return DemonstrationLog(t=t, position=pos, force=frc, source=f"model q={quantum} s={seed}")


def estimates(log: DemonstrationLog) -> dict[str, tuple[float, float]]:
    """(B, M) along z of the one contact segment, per method."""
    prm = EstimatorParams(sample_time=TS, axes=(2,))
    out = {}
    for name, lg, vel in ((METHODS[0], log, "tustin"), (METHODS[1], prefilter(log, 50.0), "tustin"),
                          (METHODS[2], log, "kalman")):
        ident = identify(lg, prm, velocity=vel)
        seg = max(ident.contact_segments, key=lambda s: s.n_samples)
        if vel == "kalman":
            q = seg.quality["kalman"]
            out[name] = (q["damping_normal"], q["inertia_normal"])
        else:
            out[name] = (float(seg.batch.B[0, 0]), float(seg.batch.M[0, 0]))
    return out


def run(seeds: int) -> tuple[dict, dict]:
    """RMS errors (B, M) per quantum and method, and the raw errors (seeds, 2)."""
    table, raw = {}, {}
    for quantum in QUANTA:
        errs = {m: [] for m in METHODS}
        for seed in range(seeds):
            est = estimates(model_log(quantum, seed))
            for m in METHODS:
                errs[m].append((est[m][0] - TRUTH["B"], est[m][1] - TRUTH["M"]))
        table[quantum] = {m: np.sqrt(np.mean(np.square(errs[m]), axis=0)) for m in METHODS}
        raw[quantum] = {m: np.asarray(errs[m]) for m in METHODS}
    return table, raw


def _figures(seeds: int, table: dict, raw: dict) -> dict:
    """The printed figures as one JSON-ready object (B in N s/m, M in kg, quanta in m)."""
    out: dict = {"benchmark": "kalman-velocity", "seeds": seeds, "truth": TRUTH,
                 "force_noise_N": FORCE_NOISE, "quanta": {}}
    for quantum in QUANTA:
        row = {}
        for m in METHODS:
            e = raw[quantum][m]
            row[m] = {"B_rms": float(table[quantum][m][0]), "M_rms": float(table[quantum][m][1]),
                      "B_bias": float(e[:, 0].mean()), "M_bias": float(e[:, 1].mean()),
                      "B_std": float(e[:, 0].std(ddof=1)) if seeds > 1 else None,
                      "M_std": float(e[:, 1].std(ddof=1)) if seeds > 1 else None}
        dd = np.abs(raw[quantum]["kalman"][:, 0]) - np.abs(raw[quantum][METHODS[1]][:, 0])
        row["paired_abs_B_error_kalman_minus_prefiltered"] = {
            "mean": float(dd.mean()),
            "stderr": float(dd.std(ddof=1) / np.sqrt(dd.size)) if seeds > 1 else None}
        out["quanta"][f"{quantum:g}"] = row
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--out", default=str(ROOT / "docs" / "kalman_velocity.png"))
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    args = ap.parse_args()
    table, raw = run(args.seeds)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(_figures(args.seeds, table, raw), fh, indent=2, sort_keys=True)
            fh.write("\n")
    print(f"RMS error over {args.seeds} seeds (B = {TRUTH['B']} N s/m, M = {TRUTH['M']} kg)")
    for quantum, row in table.items():
        print(f"quantum {quantum * 1e3:.2f} mm: " + "; ".join(
            f"{m}: B {e[0]:.3f} N s/m, M {e[1]:.4f} kg" for m, e in row.items()))
        for m, e in raw[quantum].items():  # bias and scatter over the seeds
            print(f"    {m}: B bias {e[:, 0].mean():+.4f} std {e[:, 0].std(ddof=1):.4f}; "
                  f"M bias {e[:, 1].mean():+.4f} std {e[:, 1].std(ddof=1):.4f}")
        # paired over the seeds (same logs): |B error| of Kalman less the prefiltered Tustin's
        dd = np.abs(raw[quantum]["kalman"][:, 0]) - np.abs(raw[quantum][METHODS[1]][:, 0])
        print(f"    paired |B error| kalman - prefiltered: {dd.mean():+.4f} "
              f"+- {dd.std(ddof=1) / np.sqrt(dd.size):.4f} (standard error)")
    fig = Figure(figsize=(10, 4), layout="constrained")
    axs = fig.subplots(1, 2)
    x = np.arange(len(QUANTA))
    for i, m in enumerate(METHODS):
        for j, (lab, unit) in enumerate((("damping B", "N s/m"), ("inertia M", "kg"))):
            axs[j].bar(x + (i - 1) * 0.27, [table[q][m][j] for q in QUANTA], 0.27, label=m)
            axs[j].set(xticks=x, xticklabels=[f"{q * 1e3:g} mm" for q in QUANTA],
                       xlabel="position quantisation", ylabel=f"RMS error ({unit})",
                       yscale="log", title=f"{lab} (truth {TRUTH['B' if j == 0 else 'M']})")
    axs[0].legend(fontsize=8)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
