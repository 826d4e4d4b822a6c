"""Sweep throughput: points per second on 1 and 2 worker processes, parallel efficiency.

A sweep of the ``wipe-laboratory`` plan (about 14 s simulated per replay) over a
grid of surface offsets x stiffness x tilt, run once in process (1 worker) and
once on a local pool of 2 worker processes.  The pool's start-up (spawning the
workers, importing the package and loading the compiled kernels) is timed
separately from the replays: ``points_per_s`` counts the sweep after start-up,
``points_per_s_wall`` includes it.  Efficiency = (rate on 2) / (2 x rate on 1).
The CPU time of each run (this process and its workers, the pool's start-up
measured on its own and taken off for ``cpu_ms_per_point_sweep``, an estimate) shows
what the parallel run costs beyond the replays: on a machine whose cores are busy
with other work the wall-clock rates measure the cores left, the CPU seconds do not.
``cpu_efficiency`` = (CPU s on 1) / (CPU s on 2, start-up included) is the share of
the 2-worker run's CPU that the serial run needs too; ``amdahl_efficiency`` is the
wall-clock efficiency that implies on 2 idle cores, given the sweep's serial part
(identification and design in this process, measured on a 1-point sweep).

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
    one = SweepSpec(grid=tuple(parse_axes("offset=0", "--grid", PERTURBATION_VARIABLES)))
    run_sweep(task, "log", log, one, workers=1)
    # start-up of a 2-process pool (spawn, import, kernels) measured on its own
    import multiprocessing
    import resource
    from concurrent.futures import ProcessPoolExecutor

    def cpu() -> float:
        a = resource.getrusage(resource.RUSAGE_SELF)
        b = resource.getrusage(resource.RUSAGE_CHILDREN)
        return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime

    # the serial part of every sweep (identification and the plan's design, in this
    # process) plus one point, once warm
    c0 = cpu()
    run_sweep(task, "log", log, one, workers=1)
    one_point_cpu = cpu() - c0
    t = time.perf_counter()
    c0 = cpu()
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_init_worker, initargs=(None,)) as ex:
        list(ex.map(abs, [1, 2]))
    startup = time.perf_counter() - t
    startup_cpu = cpu() - c0  # spawning and importing in 2 workers (their exit reaped)
    out: dict = {"task": "wipe-laboratory", "grid": _grid(args.points),
                 "cpu_count": os.cpu_count(), "pool_startup_s": startup,
                 "pool_startup_cpu_s": startup_cpu}
    rows = None
    for w in (1, 2):
        t = time.perf_counter()
        c = cpu()
        res = run_sweep(task, "log", log, spec, workers=w)
        wall = time.perf_counter() - t
        cpu_s = cpu() - c
        n = len(res.rows)
        # the pool's start-up as measured on its own; under other jobs' load it can exceed
        # this run's own start-up, and the rate after start-up is then not measurable
        sweep_s = wall - (startup if w > 1 else 0.0)
        sweep_s = sweep_s if sweep_s > 0.0 else float("nan")
        sweep_cpu = cpu_s - (startup_cpu if w > 1 else 0.0)
        out[f"workers_{w}"] = {"points": n, "wall_s": wall, "points_per_s_wall": n / wall,
                               "points_per_s": n / sweep_s,
                               "failed": sum(1 for r in res.rows if r["error"]),
                               "cpu_s": cpu_s, "cpu_s_per_point": cpu_s / n,
                               "cpu_ms_per_point_sweep": 1e3 * sweep_cpu / n}
        if rows is None:
            rows = json.dumps(res.rows, sort_keys=True)
        else:
            out["identical_rows"] = rows == json.dumps(res.rows, sort_keys=True)
        print(f"{w} worker(s): {n} points in {wall:.1f} s = {n / wall:.2f} points/s "
              f"({n / sweep_s:.2f} after start-up); CPU {cpu_s:.1f} s "
              f"({cpu_s / n * 1e3:.1f} ms per point, {1e3 * sweep_cpu / n:.1f} without the "
              f"start-up)", flush=True)
    r1, r2 = out["workers_1"]["points_per_s"], out["workers_2"]["points_per_s"]
    out["parallel_efficiency"] = r2 / (2 * r1)
    out["parallel_efficiency_wall"] = (out["workers_2"]["points_per_s_wall"]
                                       / (2 * out["workers_1"]["points_per_s_wall"]))
    # from CPU time (start-up included: the probe's start-up CPU is only an estimate of the
    # run's own): the CPU the 2 workers spend beyond the serial run
    cpu1, cpu2 = out["workers_1"]["cpu_s"], out["workers_2"]["cpu_s"]
    out["cpu_efficiency"] = cpu1 / cpu2
    # Amdahl: the serial part (identification and the plan's design in this process) does
    # not shrink on 2 workers; on 2 idle cores the 2-worker run would take
    # serial + (cpu2 - serial) / 2, against cpu1 on one
    serial_s = max(0.0, one_point_cpu - 1e-3 * out["workers_1"]["cpu_ms_per_point_sweep"])
    out["serial_cpu_s"] = serial_s
    out["amdahl_efficiency"] = cpu1 / (2.0 * (serial_s + (cpu2 - serial_s) / 2.0))
    print(f"pool start-up {startup:.1f} s ({startup_cpu:.1f} s CPU); parallel efficiency on 2 "
          f"workers {out['parallel_efficiency'] * 100:.0f} % wall "
          f"({out['parallel_efficiency_wall'] * 100:.0f} % with start-up), "
          f"{out['cpu_efficiency'] * 100:.0f} % from CPU time, "
          f"{out['amdahl_efficiency'] * 100:.0f} % on idle cores with the serial "
          f"{serial_s:.1f} s; identical rows: {out['identical_rows']}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
