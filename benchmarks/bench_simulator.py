"""Simulator speed: simulated seconds per wall-clock second, one core.

Runs the compiled closed-loop kernel on the built-in thesis scenarios (the
first call loads the cached compilation; a cold cache compiles once, the time
is printed) and, for scale, the plain-Python twin on a short stretch; then
the n-joint Panda press (7 flexible joints, 6-D Cartesian law, contact: see
bench_nlink.py, whose ``panda_cases`` it runs), compiled with the sampled and
the continuous controller, and Pinocchio in the loop for comparison.

Usage:  python benchmarks/bench_simulator.py [SCENARIO ...] [--repeat N]
            [--panda-duration 5.0] [--panda-repeat 3] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: no BLAS helper threads


def _first_call_in_fresh_process() -> float:
    code = ("import time; t=time.perf_counter();"
            "from impedance_pbd.scenarios import run_scenario;"
            "run_scenario('thesis-5.2-press');"
            "print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    import dataclasses

    import numpy as np

    from impedance_pbd.scenarios import build_simulation, load_scenario
    from impedance_pbd.simulation import simulate_python
    from impedance_pbd.simulation._kernel import simulate_kernel
    from impedance_pbd.simulation._runner import pack_inputs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["thesis-5.2-slide", "thesis-5.2-press",
                                                       "thesis-5.2-cartesian", "thesis-5.1"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--panda-duration", type=float, default=5.0,
                    help="simulated seconds of the compiled Panda press (0 skips it)")
    ap.add_argument("--panda-repeat", type=int, default=3,
                    help="runs per Panda case (best is kept)")
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    args = ap.parse_args()
    out: dict = {"benchmark": "simulator", "repeat": args.repeat, "scenarios": {}}

    t0 = time.perf_counter()
    first = _first_call_in_fresh_process()
    out["fresh_process_first_call_s"] = round(first, 3)
    out["fresh_process_wall_s"] = round(time.perf_counter() - t0, 3)
    print(f"fresh process, import + first simulation (cached compilation): {first:.2f} s "
          f"(wall {time.perf_counter() - t0:.2f} s)")
    runs = [(name, load_scenario(name)) for name in args.scenarios]
    slide = load_scenario("thesis-5.2-slide")
    runs.append(("  ... with newton (2)", dataclasses.replace(slide, controller=dataclasses.replace(
        slide.controller, gravity_solver="newton", gravity_iterations=2))))
    for name, sc in runs:
        setup, init, refs = build_simulation(sc)
        p = pack_inputs(setup, init, refs)
        call = (p["arm"], p["prm"], p["plant"], p["env"], p["ctrl"], p["gains"], p["refs"],
                p["y0"], p["dt"], p["n"])
        simulate_kernel(*call)  # warm
        best = float("inf")
        for _ in range(args.repeat):
            t = time.perf_counter()
            simulate_kernel(*call)
            best = min(best, time.perf_counter() - t)
        sim_s = (p["n"] - 1) * p["dt"]
        c = setup.controller
        out["scenarios"][name.strip()] = {
            "simulated_s": round(sim_s, 6), "dt_s": p["dt"], "wall_s": best,
            "real_time_factor": round(sim_s / best, 1),
            "us_per_step": round(best / (p["n"] - 1) * 1e6, 4),
            "law": c.law, "gravity": c.gravity, "gravity_solver": c.gravity_solver,
            "gravity_iterations": c.gravity_iterations, "error_at": c.error_at,
            "timing": c.timing}
        print(f"{name:24s} {sim_s:6.2f} s simulated at {p['dt'] * 1e3:g} ms: "
              f"{sim_s / best:7.0f} x real time  ({best / (p['n'] - 1) * 1e6:.2f} us/step; "
              f"law {c.law}, gravity {c.gravity} {c.gravity_solver} n={c.gravity_iterations}, "
              f"error at {c.error_at}, {c.timing})")
    # the plain-Python twin, for scale
    sc = load_scenario("thesis-5.2-slide")
    setup, init, refs = build_simulation(sc)
    m = 101
    short = dataclasses.replace(refs, t=refs.t[:m], x=refs.x[:m], xd=refs.xd[:m],
                                theta=refs.theta[:m], thetad=refs.thetad[:m],
                                thetadd=refs.thetadd[:m], q=refs.q[:m])
    t = time.perf_counter()
    simulate_python(setup, init, short)
    per = (time.perf_counter() - t) / (m - 1)
    out["python_twin"] = {"scenario": "thesis-5.2-slide", "steps": m - 1,
                          "us_per_step": round(per * 1e6, 2),
                          "real_time_factor": round(setup.time_step / per, 4)}
    print(f"plain-Python twin (thesis-5.2-slide): {per * 1e6:.0f} us/step, "
          f"{setup.time_step / per:.3f} x real time")
    del np
    if args.panda_duration > 0:
        out["panda_press"] = _panda(args.panda_duration, args.panda_repeat)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, sort_keys=True)
            fh.write("\n")


def _panda(duration: float, repeat: int) -> dict:
    """The n-joint Panda press of bench_nlink.py (compiled and Pinocchio in the loop)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/ is no package
    from bench_nlink import panda_cases

    res = panda_cases(duration, repeat)
    res.update(duration_s=duration, dt_s=1e-3)
    return res


if __name__ == "__main__":
    main()
