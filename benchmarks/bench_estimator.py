"""Benchmark of the recursive impedance estimator (samples per second, peak memory).

Runs the full recursive estimator -- virtual soft finger, RLS update, Cholesky
solve, uncertainty and model-mismatch detection (kappa search and e) -- on a
synthetic demonstration (periodic pressing and wiping on a Kelvin-Voigt
wall, two identified axes, sensor noise), on one core, and measures the
peak memory of processing a one-hour 1 kHz log, both streamed in chunks and
held as whole arrays.

Usage::

    python benchmarks/bench_estimator.py            # everything (about a minute)
    python benchmarks/bench_estimator.py --quick    # shorter throughput run, no hour log
    python benchmarks/bench_estimator.py --json PATH  # also write the figures as JSON

Targets (issue): >= 500,000 samples/s on one core; < 500 MB peak for the hour log.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from impedance_pbd.perception import (  # noqa: E402
    EstimatorParams,
    PlaneContactScenario,
    RecursiveEstimator,
)

TS = 1e-3
SCENARIO = PlaneContactScenario(periodic=True, duration=10.0, contact_start=2.0,
                                contact_end=8.0, force_noise=0.05, position_noise=1e-5)


def _signals(n: int, k0: int = 0):
    t = (np.arange(n) + k0) * TS
    pos, force = SCENARIO.signals(t, k0)
    return t, pos, force


def _peak_rss_mb() -> float:
    """Peak resident memory of this process, MB (VmHWM; ru_maxrss is inherited on fork)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def throughput(seconds: float, repeats: int = 3) -> dict[str, float]:
    n = int(round(seconds / TS))
    t, pos, force = _signals(n)
    out: dict[str, float] = {}
    cases = [
        ("model, 2 axes, decimation 1", EstimatorParams.simulation(A=0.5), 1),
        ("model, 2 axes, decimation 100", EstimatorParams.simulation(A=0.5), 100),
        ("threshold, 2 axes, decimation 100",
         EstimatorParams.simulation(A=0.5, detector="threshold"), 100),
        ("model, 3 axes, decimation 100", EstimatorParams(axes="xyz", detector="model"), 100),
    ]
    for name, prm, dec in cases:
        RecursiveEstimator(prm).run(t[:1000], pos[:1000], force[:1000])  # compile / load
        best = np.inf
        for _ in range(repeats):
            est = RecursiveEstimator(prm)
            t0 = time.perf_counter()
            est.run(t, pos, force, decimation=dec)
            best = min(best, time.perf_counter() - t0)
        out[name] = n / best
    # streaming step(): per-call cost as a 1 kHz control loop would see it
    prm = EstimatorParams.simulation(A=0.5)
    est = RecursiveEstimator(prm)
    m = 20000
    t0 = time.perf_counter()
    for k in range(m):
        est.step(t[k], pos[k], force[k])
    out["step() calls"] = m / (time.perf_counter() - t0)
    return out


def hour_stream() -> dict[str, float]:
    """One hour at 1 kHz in 60 s chunks generated on the fly (outputs decimated by 1000)."""
    prm = EstimatorParams.simulation(A=0.5)
    est = RecursiveEstimator(prm)
    chunk = 60_000
    kept = 0
    t0 = time.perf_counter()
    for c in range(60):
        t, pos, force = _signals(chunk, c * chunk)
        kept += len(est.run(t, pos, force, decimation=1000).t)
    wall = time.perf_counter() - t0
    return {"samples": 3_600_000, "wall_s": wall, "kept_rows": kept,
            "discontinuities": len(est.discontinuities), "state_MB": est.memory_bytes / 2**20,
            "peak_rss_MB": _peak_rss_mb()}


def hour_whole(decimation: int) -> dict[str, float]:
    """The whole hour held as arrays (t, position, force: 202 MB) and run in one call."""
    n = 3_600_000
    t = np.arange(n) * TS
    pos = np.empty((n, 3))
    force = np.empty((n, 3))
    for a in range(0, n, 100_000):  # fill without large temporaries
        b = min(n, a + 100_000)
        pos[a:b], force[a:b] = SCENARIO.signals(t[a:b], a)
    prm = EstimatorParams.simulation(A=0.5)
    t0 = time.perf_counter()
    res = RecursiveEstimator(prm).run(t, pos, force, decimation=decimation)
    wall = time.perf_counter() - t0
    return {"samples": n, "wall_s": wall, "decimation": decimation, "kept_rows": len(res.t),
            "discontinuities": len(res.discontinuities), "peak_rss_MB": _peak_rss_mb()}


def _child(mode: str, arg: str) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", mode, arg]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        mode, arg = args.child
        res = hour_stream() if mode == "stream" else hour_whole(int(arg))
        print(json.dumps(res))
        return
    out = _report(args.quick)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, sort_keys=True)
            fh.write("\n")


def _report(quick: bool) -> dict:
    """Print the figures and return them (rates in samples/s, times in s, memory in MB)."""
    print("impedance-pbd recursive estimator benchmark (one core)")
    print(f"  python {sys.version.split()[0]}, numpy {np.__version__}")
    seconds = 60.0 if quick else 300.0
    out: dict = {"benchmark": "estimator", "python": sys.version.split()[0],
                 "numpy": np.__version__, "throughput_data_s": seconds}
    print(f"throughput on {seconds:.0f} s of 1 kHz data (best of 3):")
    out["samples_per_s"] = throughput(seconds)
    for name, rate in out["samples_per_s"].items():
        print(f"  {name:38s} {rate:12,.0f} samples/s")
    if quick:
        return out
    print("one-hour 1 kHz log (3.6e6 samples), separate processes, peak RSS of the process:")
    s = _child("stream", "0")
    s["samples_per_s"] = s["samples"] / s["wall_s"]
    out["hour_streamed"] = s
    print(f"  streamed in 60 s chunks, decimation 1000: {s['wall_s']:.2f} s, "
          f"{s['samples'] / s['wall_s']:,.0f} samples/s, estimator state {s['state_MB']:.1f} MB, "
          f"peak RSS {s['peak_rss_MB']:.0f} MB, {s['discontinuities']} discontinuities")
    for dec in (100, 10):
        w = _child("whole", str(dec))
        w["samples_per_s"] = w["samples"] / w["wall_s"]
        out[f"hour_whole_decimation_{dec}"] = w
        print(f"  whole arrays, decimation {dec:4d}:          {w['wall_s']:.2f} s, "
              f"{w['samples'] / w['wall_s']:,.0f} samples/s, peak RSS {w['peak_rss_MB']:.0f} MB, "
              f"{w['kept_rows']} rows kept")
    return out


if __name__ == "__main__":
    main()
