"""Cross-validation of identification and planning on MuJoCo contact logs (issue 7).

Every case of ``tests/mujoco_probe.py`` (a probe pressed / slid on planes
simulated by MuJoCo, with truth measured on MuJoCo itself) is run through

* ``identify``: ``impedance_pbd.perception.identify(log,
  EstimatorParams(sample_time=log.sample_time))``, and
* ``plan``: ``impedance_pbd.pipeline.plan_from_log(load_task("wipe-laboratory"), log)``,

and one row per case and path is printed: number of contact segments (MuJoCo's
number of contacts in brackets), onset and end errors (ms, first / last contact
segment vs MuJoCo's first / last non-zero contact force), and for the longest
contact segment the normal error (deg), the surface error along the true normal
(mm), the apparent stiffness with its uncertainty vs ``K K_v / (K + K_v)`` and
the environment stiffness with its interval vs the calibrated truth ``K``.  A
path that raises ``InputError`` prints the message in its row.

Usage::

    python benchmarks/mujoco_crossval.py [--json PATH] [--case NAME ...]

Acceptance (issue 7): segments = contacts, |onset|, |end| <= 30 ms, normal <= 2 deg,
surface <= 1 mm, k_app within 2 %, k_E within 5 % where K < 2 K_v (else the
interval holds K).  Needs ``mujoco`` (the ``dev`` extra).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import mujoco_probe as mp  # noqa: E402

from impedance_pbd.errors import InputError  # noqa: E402
from impedance_pbd.perception import EstimatorParams, identify  # noqa: E402
from impedance_pbd.pipeline import load_task, plan_from_log  # noqa: E402


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _num(x: float | None) -> float | None:
    """JSON-safe float (None for inf / NaN / missing)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def evaluate(name: str, path: str, task) -> dict:
    """One case through one path: the figures of the table, as a dictionary."""
    log, truth = mp.case(name)
    row: dict = {"case": name, "path": path, "contacts": truth.n_contacts,
                 "K": truth.stiffness, "mu": truth.mu, "force_noise": truth.force_noise,
                 "sample_time": truth.sample_time}
    t0 = time.perf_counter()
    try:
        if path == "identify":
            ident = identify(log, EstimatorParams(sample_time=log.sample_time))
            plan = None
        else:
            ident, plan = plan_from_log(task, log)
    except InputError as exc:
        row["error"] = str(exc)
        row["seconds"] = time.perf_counter() - t0
        return row
    row["seconds"] = time.perf_counter() - t0
    segs = ident.contact_segments
    K_v = ident.params.K_v
    row["K_v"] = K_v
    row["k_app_expected"] = truth.stiffness * K_v / (truth.stiffness + K_v)
    row["segments"] = len(segs)
    row["segment_spans"] = [[s.start_time, s.end_time] for s in segs]
    if plan is not None:
        row["plan_contacts"] = len(plan.contacts)
    if not segs:
        row["error"] = "no contact segment identified"
        return row
    row["onset_error_ms"] = (segs[0].start_time - truth.contact_start) * 1e3
    row["end_error_ms"] = (segs[-1].end_time - truth.contact_end) * 1e3
    s = max(segs, key=lambda s: s.end_time - s.start_time)
    if s.normal is not None:
        row["normal_error_deg"] = _angle_deg(np.asarray(s.normal), truth.normal)
        row["surface_error_mm"] = (float(truth.normal @ s.surface_point)
                                   - truth.surface_offset) * 1e3
    row["k_app"] = _num(s.apparent_stiffness)
    row["k_app_sigma"] = _num(s.apparent_stiffness_uncertainty)
    row["k_E"] = _num(s.environment_stiffness)
    row["k_E_interval"] = ([_num(v) for v in s.environment_stiffness_interval]
                           if s.environment_stiffness_interval is not None else None)
    return row


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def _interval(iv) -> str:
    if iv is None:
        return "-"
    lo, hi = iv
    return f"[{_fmt(lo, '.0f')}, {'inf' if hi is None else format(hi, '.0f')}]"


def print_table(rows: list[dict]) -> None:
    head = (f"{'case':<12} {'path':<8} {'seg':>5} {'onset':>7} {'end':>7} {'normal':>7} "
            f"{'surface':>8} {'k_app +- sigma (expected)':>30} "
            f"{'k_E [interval] (truth)':>32}")
    units = (f"{'':<12} {'':<8} {'(n)':>5} {'ms':>7} {'ms':>7} {'deg':>7} {'mm':>8} "
             f"{'N/m':>30} {'N/m':>32}")
    print(head)
    print(units)
    print("-" * len(head))
    for r in rows:
        lead = f"{r['case']:<12} {r['path']:<8} "
        if "segments" not in r:
            print(lead + f"InputError: {r['error']}")
            continue
        seg = f"{r['segments']}({r['contacts']})"
        if "onset_error_ms" not in r:
            print(lead + f"{seg:>5} {r['error']}")
            continue
        kapp = (f"{_fmt(r['k_app'], '.1f')} +- {_fmt(r['k_app_sigma'], '.3g')} "
                f"({r['k_app_expected']:.1f})")
        kE = f"{_fmt(r['k_E'], '.0f')} {_interval(r['k_E_interval'])} ({r['K']:.0f})"
        print(lead + f"{seg:>5} {r['onset_error_ms']:>7.1f} {r['end_error_ms']:>7.1f} "
              f"{_fmt(r.get('normal_error_deg'), '7.2f')} "
              f"{_fmt(r.get('surface_error_mm'), '8.3f')} {kapp:>30} {kE:>32}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
    ap.add_argument("--case", action="append", choices=list(mp.CASES),
                    help="only these cases (repeatable; default all)")
    args = ap.parse_args(argv)
    names = args.case or list(mp.CASES)
    task = load_task("wipe-laboratory")
    t0 = time.perf_counter()
    for name in names:
        mp.case(name)
    t_gen = time.perf_counter() - t0
    rows = [evaluate(name, path, task) for name in names for path in ("identify", "plan")]
    print_table(rows)
    print(f"\n{len(names)} MuJoCo cases generated in {t_gen:.1f} s (mujoco "
          f"{mp.mujoco.__version__}); seg = contact segments (MuJoCo contacts); normal and "
          "surface errors and stiffness of the longest contact segment.")
    if args.json:
        out = {"cases": {n: {"stiffness": mp.case(n)[1].stiffness,
                             "contact_start": mp.case(n)[1].contact_start,
                             "contact_end": mp.case(n)[1].contact_end,
                             "normal": mp.case(n)[1].normal.tolist(),
                             "surface_offset": mp.case(n)[1].surface_offset}
                         for n in names},
               "rows": rows}
        Path(args.json).write_text(json.dumps(out, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
