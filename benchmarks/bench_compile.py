"""What a first run compiles: each kernel's compile time and the first ``demo``.

Every measurement runs in a fresh process with an empty ``NUMBA_CACHE_DIR``:

* **per kernel**: the demo's compiled entry kernels compiled one at a time, by
  the signature a demo run uses (the simulator, the Cartesian tracker, the
  motor-side reference) or through the warm-up calls of
  :mod:`impedance_pbd.cli._warm` (the estimator's, and the whole background
  job of a first demo); CPU seconds (``time.process_time``) and wall seconds,
  nested compilations (the laboratory arm's helpers, ``_gains``) included;
* **first demo**: ``impedance-pbd demo -q`` on an empty cache, wall and CPU
  seconds (user + sys of the command and its child processes: the background
  estimator compilation, the figure workers), then the same with the cache it
  filled (warm).

On a shared machine the CPU seconds are the figure other jobs disturb least;
the wall time of the first demo shows the background compilation only where a
second core is free.

Usage::

    python benchmarks/bench_compile.py [--json PATH] [--skip-demo]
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

_SIGS = r"""
from numba import types as t
F = t.float64
I = t.int64
def A(nd):
    return t.Array(F, nd, "C")
"""

# name -> code run in a fresh process; it prints one JSON line {"cpu_s": .., "wall_s": ..}
_JOBS = {
    "simulator (simulation._kernel.simulate_kernel)": _SIGS + r"""
from impedance_pbd.simulation._kernel import simulate_kernel as f
sig = (I, A(1), A(1), A(1), A(1), A(3), A(2), A(1), F, I)
""",
    "estimator (perception._kernel.run_estimator, warm-up)": r"""
from impedance_pbd.cli import _warm
class _F:
    def compile(self, sig):
        _warm.warm_estimator()
f, sig = _F(), None
""",
    "background job (cli._warm: tracker, motor side, estimator)": r"""
from impedance_pbd.cli import _warm
class _F:
    def compile(self, sig):
        _warm.main()
f, sig = _F(), None
""",
    "Cartesian tracker (simulation._references._track)": _SIGS + r"""
from impedance_pbd.simulation._references import _track as f
sig = (I, A(1), A(2), A(2), A(2), A(1), A(1), I, F, F)
""",
    "motor-side reference (simulation._references._motor_side)": _SIGS + r"""
from impedance_pbd.simulation._references import _motor_side as f
sig = (I, A(1), F, F, A(2), A(2), A(2), F)
""",
}

_TIMED = r"""
import json, time
c0, w0 = time.process_time(), time.perf_counter()
f.compile(sig)
print(json.dumps({"cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - w0}))
"""


def _fresh_env(tmp: str, name: str) -> dict:
    return dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / name))


def kernel_times() -> dict[str, dict[str, float]]:
    """Compile time of each kernel alone, each in a fresh process and cache."""
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, setup) in enumerate(_JOBS.items()):
            run = subprocess.run([sys.executable, "-c", setup + _TIMED],
                                 env=_fresh_env(tmp, f"k{i}"), capture_output=True, text=True)
            if run.returncode:
                raise RuntimeError(f"{name}: {run.stderr}")
            res[name] = json.loads(run.stdout.strip().splitlines()[-1])
    return res


def _demo(out: Path, env: dict) -> dict[str, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "impedance_pbd.cli", "demo", "--out", str(out),
                          "-q"], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if run.returncode:
        raise RuntimeError(f"impedance-pbd demo failed ({run.returncode}): {run.stderr}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu}


def demo_times() -> dict[str, dict[str, float]]:
    """The first demo on an empty cache, then a warm one on the cache it filled."""
    with tempfile.TemporaryDirectory() as tmp:
        env = _fresh_env(tmp, "cache")
        return {"first": _demo(Path(tmp) / "o1", env), "warm": _demo(Path(tmp) / "o2", env)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="also write the figures to this file")
    ap.add_argument("--skip-demo", action="store_true", help="only the per-kernel times")
    args = ap.parse_args()
    res: dict = {"cpus": len(os.sched_getaffinity(0)), "kernels": kernel_times()}
    for name, r in res["kernels"].items():
        print(f"{name:58s} {r['cpu_s']:6.1f} s CPU  {r['wall_s']:6.1f} s wall")
    if not args.skip_demo:
        res["demo"] = demo_times()
        for name, r in res["demo"].items():
            print(f"demo, {name:52s} {r['cpu_s']:6.1f} s CPU  {r['wall_s']:6.1f} s wall")
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
