"""Benchmark of the demonstration pipeline (``impedance-pbd demo``'s numerical part).

Times each stage of ``run_task`` -- the simulated demonstration, identification and
plan design, and the five replays -- for both built-in tasks, in simulated seconds
per wall-clock second, after a warm-up run (so numba's compilation, cached on disk,
is not counted; the first run of a fresh install pays it once, about 20 s here).

Usage::

    python benchmarks/bench_demo.py
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from impedance_pbd.pipeline import load_task, run_task  # noqa: E402


def main() -> None:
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
        print(f"{name}: run_task {wall:.3f} s wall for {sim_s:.1f} s simulated "
              f"({sim_s / wall:.0f}x real time); first call in this process {warm:.2f} s")
        for stage, s in res.timings.items():
            print(f"    {stage:>26}: {s:.3f} s")


if __name__ == "__main__":
    main()
