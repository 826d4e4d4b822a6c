"""Sweep throughput: points per second on 1 and 2 worker processes, parallel efficiency.

A sweep of the ``wipe-laboratory`` plan (about 14 s simulated per replay) over a
grid of surface offsets x stiffness x tilt, run once in process (1 worker) and
once on a local pool of 2 worker processes.  The pool's start-up (spawning the
workers, importing the package and loading the compiled kernels) is timed
separately from the replays: ``points_per_s`` counts the sweep after start-up,
``points_per_s_wall`` includes it.  Efficiency = (rate on 2) / (2 x rate on 1).
The CPU time of each run (this process and its workers) shows what the
scheduling costs beyond the replays: on a machine whose cores are busy with
other work the rates measure the cores left, the CPU seconds per point do not.

Usage: ``python benchmarks/bench_sweep.py [--points 500] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time


def _grid(points: int) -> str:
    n_off = 10
    n_st = 5
    n_tilt = max(1, math.ceil(points / (n_off * n_st)))
    return f"offset=-0.03:0.01:{n_off},stiffness=1e4:1e6:{n_st}:log,tilt=0:10:{n_tilt}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=500)
    ap.add_argument("--json", default=None, metavar="PATH", help="write the figures here")
    args = ap.parse_args()

    from impedance_pbd.pipeline import load_task
    from impedance_pbd.pipeline._demonstrate import demonstrate
    from impedance_pbd.pipeline._sweep import (
        PERTURBATION_VARIABLES,
        SweepSpec,
        _init_worker,
        parse_axes,
        run_sweep,
    )

    task = load_task("wipe-laboratory")
    log = demonstrate(task).log
    spec = SweepSpec(grid=tuple(parse_axes(_grid(args.points), "--grid",
                                           PERTURBATION_VARIABLES)))
    # warm the kernels in this process (the 1-worker run should not pay compilation)
    run_sweep(task, "log", log, SweepSpec(grid=tuple(parse_axes("offset=0", "--grid",
                                                                PERTURBATION_VARIABLES))),
              workers=1)
    # start-up of a 2-process pool (spawn, import, kernels) measured on its own
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    t = time.perf_counter()
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_init_worker, initargs=(None,)) as ex:
        list(ex.map(abs, [1, 2]))
    startup = time.perf_counter() - t
    out: dict = {"task": "wipe-laboratory", "grid": _grid(args.points),
                 "cpu_count": os.cpu_count(), "pool_startup_s": startup}
    rows = None
    import resource

    def cpu() -> float:
        a = resource.getrusage(resource.RUSAGE_SELF)
        b = resource.getrusage(resource.RUSAGE_CHILDREN)
        return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime

    for w in (1, 2):
        t = time.perf_counter()
        c = cpu()
        res = run_sweep(task, "log", log, spec, workers=w)
        wall = time.perf_counter() - t
        cpu_s = cpu() - c
        n = len(res.rows)
        sweep_s = wall - (startup if w > 1 else 0.0)
        out[f"workers_{w}"] = {"points": n, "wall_s": wall, "points_per_s_wall": n / wall,
                               "points_per_s": n / sweep_s,
                               "failed": sum(1 for r in res.rows if r["error"]),
                               "cpu_s": cpu_s, "cpu_s_per_point": cpu_s / n}
        if rows is None:
            rows = json.dumps(res.rows, sort_keys=True)
        else:
            out["identical_rows"] = rows == json.dumps(res.rows, sort_keys=True)
        print(f"{w} worker(s): {n} points in {wall:.1f} s = {n / wall:.2f} points/s "
              f"({n / sweep_s:.2f} after start-up); CPU {cpu_s:.1f} s "
              f"({cpu_s / n * 1e3:.0f} ms per point, start-up included)", flush=True)
    r1, r2 = out["workers_1"]["points_per_s"], out["workers_2"]["points_per_s"]
    out["parallel_efficiency"] = r2 / (2 * r1)
    out["parallel_efficiency_wall"] = (out["workers_2"]["points_per_s_wall"]
                                       / (2 * out["workers_1"]["points_per_s_wall"]))
    print(f"pool start-up {startup:.1f} s; parallel efficiency on 2 workers "
          f"{out['parallel_efficiency'] * 100:.0f} % ({out['parallel_efficiency_wall'] * 100:.0f} "
          f"% with start-up); identical rows: {out['identical_rows']}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
