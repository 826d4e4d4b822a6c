"""n-joint simulator speed: the Panda press, simulated seconds per wall-clock second.

The Franka Panda (7 flexible joints, K = 7000 N m/rad, B = 0.1 kg m^2) presses
a Kelvin-Voigt table (1e4 N/m) with the 6-D Cartesian impedance law (2000 N/m,
50 N m/rad, null-space damping) evaluated at q_bar(theta), joint-torque
feedback, fixed-step Dormand-Prince at 1 ms.  Two engines of the same loop
(simulation/_nlink.py; their trajectories agree to 1e-9): the compiled numba
kernel over the chain Pinocchio parses (simulation/_nlink_kernel.py,
robots/_chain.py) and Pinocchio's C++ algorithms in a plain numpy loop.  Two
controller timings: the 1 kHz sampled controller (zero-order hold, the real
robot's) and the continuous one (the law at every one of the six stages).

Both wall-clock and process CPU time are reported: on a shared machine the
CPU figure is the one-core speed, the wall figure what this run got.

Usage:  python benchmarks/bench_nlink.py [--duration 5.0] [--repeat 3] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: no BLAS helper threads


def press(timing: str, duration: float, engine: str):
    import numpy as np

    from impedance_pbd.contact import Environment, KelvinVoigt, Plane
    from impedance_pbd.control import CartesianGainsN
    from impedance_pbd.robots import panda
    from impedance_pbd.simulation import NLinkReferences, NLinkSetup, simulate_nlink

    arm = panda()
    x0, R0 = arm.end_effector_pose(arm.home)
    gains = CartesianGainsN(stiffness=2000.0, damping=80.0, rotational_stiffness=50.0,
                            rotational_damping=5.0, nullspace_damping=1.0)
    env = Environment(Plane(point=x0 - [0, 0, 0.01], normal=[0, 0, 1]), KelvinVoigt(1e4, 50.0))
    n = int(round(duration / 1e-3)) + 1
    x_ref = x0 - [0.0, 0.0, 0.015]
    refs = NLinkReferences(x=np.tile(x_ref, (n, 1)), rotation=R0)
    c0 = time.process_time()
    r = simulate_nlink(NLinkSetup(arm, gains, env, timing=timing, dt=1e-3), refs,
                       engine=engine)
    return r, time.process_time() - c0


def panda_cases(duration: float, repeat: int) -> dict:
    """The Panda press on both engines and both timings, printed and returned.

    Parameters
    ----------
    duration : float
        Simulated seconds of the compiled runs, s (Pinocchio in the loop runs a
        fifth of it, at least 0.2 s).
    repeat : int
        Runs per case; the fastest (wall) run and the least CPU time are kept.

    Returns
    -------
    dict
        ``{"cases": {"<engine>-<timing>": {...}}, "speedup_sampled": float,
        "compile_or_cache_load_s": float}``; times in s, forces in N.
    """
    out: dict = {"cases": {}}
    t0 = time.perf_counter()
    press("sampled", 0.002, "compiled")  # compile (or load the numba cache)
    out["compile_or_cache_load_s"] = round(time.perf_counter() - t0, 3)
    for engine, span_s in (("compiled", duration), ("pinocchio", max(0.2, duration / 5))):
        for timing in ("sampled", "continuous"):
            best, cpu = None, None
            for _ in range(max(1, repeat)):
                r, c = press(timing, span_s, engine)
                best = r if best is None or r.wall_time < best.wall_time else best
                cpu = c if cpu is None else min(cpu, c)
            span = float(best.t[-1])
            case = {
                "simulated_s": round(span, 3),
                "wall_s": round(best.wall_time, 4),
                "real_time_factor": round(best.real_time_factor, 2),
                "cpu_real_time_factor": round(span / cpu, 2) if cpu > 0 else None,
                "us_per_step": round(1e6 * best.wall_time / (best.t.size - 1), 2),
                "final_normal_force_N": round(float(best.f_n[-1]), 6),
            }
            out["cases"][f"{engine}-{timing}"] = case
            print(f"panda press, {engine:9s} {timing:10s}: {case['real_time_factor']:8.2f}x "
                  f"real time wall, {case['cpu_real_time_factor']:8.2f}x CPU "
                  f"({case['us_per_step']:.1f} us per 1 ms step), final force "
                  f"{best.f_n[-1]:.4f} N")
    out["speedup_sampled"] = round(out["cases"]["compiled-sampled"]["real_time_factor"]
                                   / out["cases"]["pinocchio-sampled"]["real_time_factor"], 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0,
                    help="simulated seconds (compiled; Pinocchio-in-the-loop runs a fifth)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (best is kept)")
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    args = ap.parse_args()
    t0 = time.perf_counter()
    import pinocchio

    from impedance_pbd.robots import panda

    panda()
    load = time.perf_counter() - t0
    out = {"benchmark": "nlink-panda-press", "duration_s": args.duration, "dt_s": 1e-3,
           "pinocchio": pinocchio.__version__, "model_load_s": round(load, 3)}
    out.update(panda_cases(args.duration, args.repeat))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, sort_keys=True)
            fh.write("\n")


if __name__ == "__main__":
    main()
