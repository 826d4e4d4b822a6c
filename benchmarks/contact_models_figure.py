"""Hunt-Crossley vs Kelvin-Voigt (issue 14, part 2): measured table and docs/contact_models.png.

Simulated surfaces (the cases of tests/test_contact_models.py: 0.05 N force and
10 um position noise), identified with ``identify(..., contact_models=True)``.

    python benchmarks/contact_models_figure.py [--out docs/contact_models.png] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_contact_models import _identified, _main  # noqa: E402

from impedance_pbd.perception import fit_contact_models  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "contact_models.png"))
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    args = ap.parse_args()
    rows = []
    cases = [("kelvin-voigt", 1.0), ("hunt-crossley", 1.2), ("hunt-crossley", 1.5),
             ("hunt-crossley", 1.75), ("hunt-crossley", 2.0)]
    print(f"{'data':18s} {'k true':>10s} {'HC k':>10s} {'err':>6s} {'HC n [95 %]':>22s} "
          f"{'KV k':>8s} {'BIC KV - HC':>12s} preferred")
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    axs = fig.subplots(2, 2)
    for model, e in cases:
        sc, _, ident = _identified(model, e)
        seg = _main(ident)
        cm = seg.quality["contact_model"]
        hc, kv = cm["hunt_crossley"], cm["kelvin_voigt"]
        half = 1.96 * hc["exponent_stderr"]
        rows.append({"data": model, "exponent_true": e, "k_true": float(sc.stiffness),
                     "hc_k": float(hc["k"]), "hc_k_error": float(hc["k"] / sc.stiffness - 1),
                     "hc_exponent": float(hc["exponent"]),
                     "hc_exponent_interval_95": [float(hc["exponent"] - half),
                                                 float(hc["exponent"] + half)],
                     "kv_k": float(kv["k"]), "delta_bic_kv_minus_hc": float(cm["delta_bic"]),
                     "preferred": cm["preferred"]})
        print(f"{model + ' ' + str(e):18s} {sc.stiffness:10.4g} {hc['k']:10.4g} "
              f"{100 * (hc['k'] / sc.stiffness - 1):+5.1f}% {hc['exponent']:7.4f} "
              f"[{hc['exponent'] - half:.4f}, {hc['exponent'] + half:.4f}] {kv['k']:8.4g} "
              f"{cm['delta_bic']:12.1f} {cm['preferred']}")
        if (model, e) not in (("kelvin-voigt", 1.0), ("hunt-crossley", 1.5)):
            continue
        col = 0 if model == "kelvin-voigt" else 1
        t, p, f = sc.log_arrays(1e-3)
        ax = list(ident.params.axes)
        s0, s1 = seg.start_index, seg.end_index + 1
        r = fit_contact_models(p[:, ax], f[:, ax], np.asarray(seg.normal)[ax],
                               seg.surface_offset, 1e-3, s0, s1)
        n = r["hunt_crossley"].normal
        delta = r["hunt_crossley"].params["surface_offset"] - p[s0:s1][:, ax] @ n
        fn = -(f[s0:s1][:, ax] @ n)
        a = axs[0, col]
        a.plot(1e3 * delta, fn, ".", ms=1, color="0.6", label="data")
        for key, c in (("kelvin_voigt", "C0"), ("hunt_crossley", "C1")):
            fit = r[key]
            a.plot(1e3 * delta, fn - fit.residuals, ".", ms=1, color=c,
                   label=f"{fit.model} (BIC {fit.bic:.0f})")
            axs[1, col].plot(1e3 * delta, fit.residuals, ".", ms=1, color=c,
                             label=f"{fit.model}: RMS {fit.residual_rms:.3f} N")
        a.set(xlabel="penetration (mm)", ylabel="normal force (N)",
              title=f"{model} data (n = {e}): preferred {r['preferred']}")
        a.legend(fontsize=7, markerscale=8)
        axs[1, col].set(xlabel="penetration (mm)", ylabel="residual (N)",
                        title="residuals of the two models")
        axs[1, col].legend(fontsize=7, markerscale=8)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"benchmark": "contact-models", "cases": rows}, fh, indent=2,
                      sort_keys=True)
            fh.write("\n")


if __name__ == "__main__":
    main()
