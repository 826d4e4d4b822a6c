"""Benchmark of ``impedance-pbd demo`` warm: the pipeline and the written outputs.

Times each stage of ``run_task`` -- the simulated demonstration, identification and
plan design, and the five replays -- for both built-in tasks, after a warm-up run
(so numba's compilation, cached on disk, is not counted), and for
``wipe-laboratory`` the writing of the outputs
(:func:`impedance_pbd.cli._demo.write_task_outputs`: the plan, the log, 16 PNG
figures drawn in 2 worker processes while the plotly figures are built, and
``report.html``), with 2 workers and with 1.

Usage::

    python benchmarks/bench_demo.py [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from impedance_pbd.pipeline import load_task, run_task  # noqa: E402


def _time_outputs(res, workers: int) -> dict:
    """Wall seconds of writing the demo's outputs of ``res`` (best of 2)."""
    from impedance_pbd._io import write_json
    from impedance_pbd.logs import write_log
    from impedance_pbd.pipeline import summarize
    from impedance_pbd.report._pipeline_figures import write_pipeline_report

    best: dict | None = None
    for _ in range(2):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            t0 = time.perf_counter()
            summary = summarize(res)
            res.plan.write(out)
            write_log(res.log, out / "demonstration.csv")
            write_json(out / "identification.json", res.identification.to_dict())
            t1 = time.perf_counter()
            write_pipeline_report(res, summary, out, workers=workers)
            t2 = time.perf_counter()
            write_json(out / "summary.json", summary)
            t3 = time.perf_counter()
        cur = {"plan_log_identification_s": t1 - t0, "figures_and_report_s": t2 - t1,
               "total_s": t3 - t0}
        if best is None or cur["total_s"] < best["total_s"]:
            best = cur
    return best


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark; print a table (or JSON with ``--json``) and return the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)
    report: dict = {"cpus": os.cpu_count(), "tasks": {}}
    for name in ("wipe-laboratory", "wipe-simulation"):
        task = load_task(name)
        t0 = time.perf_counter()
        run_task(task)  # warm-up (compilation from the cache)
        warm = time.perf_counter() - t0
        best = None
        for _ in range(3):
            t0 = time.perf_counter()
            res = run_task(task)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                best = (wall, res)
        wall, res = best
        sim_s = res.log.duration * (1 + len(res.replays))
        entry = {"run_task_s": wall, "simulated_s": sim_s, "first_call_s": warm,
                 "stages_s": dict(res.timings)}
        if name == "wipe-laboratory":
            entry["write_outputs"] = {f"workers_{w}": _time_outputs(res, w) for w in (2, 1)}
        report["tasks"][name] = entry
        if not args.json:
            print(f"{name}: run_task {wall:.3f} s wall for {sim_s:.1f} s simulated "
                  f"({sim_s / wall:.0f}x real time); first call in this process {warm:.2f} s")
            for stage, s in res.timings.items():
                print(f"    {stage:>26}: {s:.3f} s")
            for w, t in entry.get("write_outputs", {}).items():
                print(f"    write outputs ({w.replace('_', ' ')}): "
                      f"plan+log+identification {t['plan_log_identification_s']:.2f} s, "
                      f"write figures + report.html {t['figures_and_report_s']:.2f} s, "
                      f"total {t['total_s']:.2f} s")
    if args.json:
        print(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main()
