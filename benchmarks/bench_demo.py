"""Benchmark of ``impedance-pbd demo``: the first run (compilation) and a warm run.

Three parts, each in fresh processes, so that what a user waits for is measured:

* **first run**: ``impedance-pbd demo`` with an empty ``NUMBA_CACHE_DIR`` (what a
  fresh install compiles), then **warm runs** with that cache filled, both with
  wall time and CPU time (user + sys of the command and its worker processes;
  on a shared machine the CPU time is the figure that other jobs disturb least);
* **compile time per kernel**: ``run_task`` on the demo's task with another empty
  cache, timed with numba's event API (``numba:compile``), self time per
  compiled function and signature (nested compilations counted where they run);
* **stages**: ``run_task`` stage by stage and the writing of the outputs
  (:func:`impedance_pbd.cli._demo.write_task_outputs`: plan, log, the 10 PNG
  figures drawn in 2 worker processes while the plotly figures are built, and
  ``report.html``), in this process after a warm-up; then both the way the
  demo runs them: the 8 identification figures drawn in 2 workers forked on
  the identification (``run_task(on_identified=FigureDrawing.start)``) while
  the replays run, the other 2 here while the workers finish.

Usage::

    python benchmarks/bench_demo.py [--json PATH] [--warm-runs N] [--skip-cold]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TASK = "wipe-laboratory"

_COMPILE_PROBE = r"""
import json, sys, time
from collections import defaultdict
from numba.core import event
with event.install_recorder("numba:compile") as rec:
    t0 = time.process_time()
    from impedance_pbd.pipeline import load_task, run_task
    run_task(load_task(sys.argv[1]))
    cpu = time.process_time() - t0
stack, own = [], defaultdict(float)
for ts, ev in rec.buffer:
    d = ev.data["dispatcher"]
    key = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
    if ev.is_start:
        stack.append([key, ts, 0.0])
    else:
        k, start, child = stack.pop()
        own[k] += ts - start - child
        if stack:
            stack[-1][2] += ts - start
print(json.dumps({"run_task_cpu_s": cpu, "compile_wall_s": dict(own)}))
"""


def _cli(out: Path, env: dict) -> dict:
    """Wall and CPU seconds (command + its children) of one ``impedance-pbd demo``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "impedance_pbd.cli", "demo", "--out", str(out),
                          "-q"], env=env, capture_output=True, text=True)
    if run.returncode:
        raise RuntimeError(f"impedance-pbd demo failed ({run.returncode}): {run.stderr}")
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu}


def _demo_runs(warm_runs: int, cold: bool) -> dict:
    res: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))
        if cold:
            res["first_run"] = _cli(Path(tmp) / "out0", env)
        else:
            _cli(Path(tmp) / "out0", env)  # fills the cache
        warm = [_cli(Path(tmp) / f"out{i + 1}", env) for i in range(warm_runs)]
        res["warm"] = min(warm, key=lambda r: r["wall_s"])
        res["warm_runs"] = warm
    return res


def _compile_costs() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        out = subprocess.run([sys.executable, "-c", _COMPILE_PROBE, TASK], env=env,
                             check=True, capture_output=True, text=True)
    data = json.loads(out.stdout.strip().splitlines()[-1])
    own = sorted(data["compile_wall_s"].items(), key=lambda kv: -kv[1])
    return {"run_task_cpu_s": data["run_task_cpu_s"],
            "compile_wall_s_total": sum(v for _, v in own),
            "per_kernel_wall_s": dict(own)}


def _stages() -> dict:
    from impedance_pbd.cli._demo import write_task_outputs
    from impedance_pbd.pipeline import load_task, run_task

    task = load_task(TASK)
    run_task(task)  # warm-up (compilation from the cache)
    best = None
    for _ in range(3):
        t0 = time.perf_counter()
        r = run_task(task)
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, r)
    wall, result = best
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        c0 = time.process_time()
        t0 = time.perf_counter()
        write_task_outputs(result, Path(tmp), lambda _m: None)
        out_wall = time.perf_counter() - t0
        out_cpu = time.process_time() - c0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        n_png = len(list((Path(tmp) / "figures").glob("*.png")))
        size = (Path(tmp) / "report.html").stat().st_size
    return {"run_task_s": wall, "stages_s": dict(result.timings),
            "simulated_s": result.log.duration * (1 + len(result.replays)),
            "write_outputs": {"wall_s": out_wall, "cpu_s_main": out_cpu,
                              "cpu_s_workers": (after.ru_utime - before.ru_utime)
                              + (after.ru_stime - before.ru_stime),
                              "png_figures": n_png, "report_html_mb": size / 1e6},
            "overlapped": _overlapped(task)}


def _overlapped(task) -> dict:
    """``run_task`` + outputs as the demo runs them (figures drawn from the identification)."""
    from impedance_pbd.cli._demo import write_task_outputs
    from impedance_pbd.pipeline import run_task
    from impedance_pbd.report._pipeline_figures import FigureDrawing

    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        c0 = time.process_time()
        t0 = time.perf_counter()
        drawing = FigureDrawing()
        try:
            result = run_task(task, on_identified=drawing.start)
            t1 = time.perf_counter()
            write_task_outputs(result, Path(tmp), lambda _m: None, drawing=drawing)
        finally:
            drawing.close()
        t2 = time.perf_counter()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"run_task_s": t1 - t0, "outputs_s": t2 - t1, "wall_s": t2 - t0,
            "cpu_s_main": time.process_time() - c0,
            "cpu_s_workers": (after.ru_utime - before.ru_utime)
            + (after.ru_stime - before.ru_stime)}


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark; print the figures (and write them as JSON with ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="PATH", help="also write the figures to PATH as JSON")
    ap.add_argument("--warm-runs", type=int, default=3, metavar="N",
                    help="warm runs of the command, the fastest is reported (default: 3)")
    ap.add_argument("--skip-cold", action="store_true",
                    help="leave out the first run and the per-kernel compile times")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    report: dict = {"cpus": os.cpu_count(), "load_average_at_start": load}
    report["demo"] = _demo_runs(args.warm_runs, cold=not args.skip_cold)
    if not args.skip_cold:
        report["compile"] = _compile_costs()
    report["stages"] = _stages()
    d = report["demo"]
    print(f"{report['cpus']} CPUs, load average {load:.1f} at the start")
    if "first_run" in d:
        f = d["first_run"]
        print(f"first demo (empty numba cache): {f['wall_s']:.1f} s wall, {f['cpu_s']:.1f} s CPU")
        c = report["compile"]
        print(f"  compilation (run_task, numba events): {c['compile_wall_s_total']:.1f} s wall "
              f"(run_task {c['run_task_cpu_s']:.1f} s CPU); by kernel:")
        for k, v in list(c["per_kernel_wall_s"].items())[:8]:
            print(f"    {v:6.2f} s  {k}")
    w = d["warm"]
    print(f"warm demo: {w['wall_s']:.2f} s wall, {w['cpu_s']:.2f} s CPU (best of "
          f"{len(d['warm_runs'])})")
    s = report["stages"]
    print(f"  run_task {s['run_task_s']:.2f} s for {s['simulated_s']:.0f} simulated s: "
          + ", ".join(f"{k} {v:.2f} s" for k, v in s["stages_s"].items()))
    o = s["write_outputs"]
    print(f"  write outputs: {o['wall_s']:.2f} s wall, CPU {o['cpu_s_main']:.2f} s here + "
          f"{o['cpu_s_workers']:.2f} s in the figure workers; {o['png_figures']} PNGs, "
          f"report.html {o['report_html_mb']:.1f} MB")
    v = s["overlapped"]
    print(f"  as the demo runs them (figures from the identification on): {v['wall_s']:.2f} s "
          f"wall (run_task {v['run_task_s']:.2f} s, outputs {v['outputs_s']:.2f} s), CPU "
          f"{v['cpu_s_main']:.2f} s here + {v['cpu_s_workers']:.2f} s in the workers")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    main()
