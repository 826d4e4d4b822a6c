"""n-joint simulator speed: the Panda press, simulated seconds per wall-clock second.

The Franka Panda (7 flexible joints, K = 7000 N m/rad, B = 0.1 kg m^2) presses
a Kelvin-Voigt table (1e4 N/m) with the 6-D Cartesian impedance law (2000 N/m,
50 N m/rad, null-space damping) evaluated at q_bar(theta), joint-torque
feedback, fixed-step Dormand-Prince at 1 ms; Pinocchio's C++ algorithms in a
plain numpy loop (simulation/_nlink.py).  Two controller timings: the 1 kHz
sampled controller (zero-order hold, the real robot's) and the continuous one
(the law at every one of the six integrator stages).

Usage:  python benchmarks/bench_nlink.py [--duration 2.0] [--repeat 3] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: no BLAS helper threads


def press(timing: str, duration: float):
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
    r = simulate_nlink(NLinkSetup(arm, gains, env, timing=timing, dt=1e-3), refs)
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (best is kept)")
    ap.add_argument("--json", metavar="PATH", help="write the figures as one JSON object")
    args = ap.parse_args()
    t0 = time.perf_counter()
    import pinocchio

    from impedance_pbd.robots import panda

    panda()
    load = time.perf_counter() - t0
    out = {"benchmark": "nlink-panda-press", "duration_s": args.duration, "dt_s": 1e-3,
           "pinocchio": pinocchio.__version__, "model_load_s": round(load, 3), "cases": {}}
    for timing in ("sampled", "continuous"):
        best = None
        for _ in range(max(1, args.repeat)):
            r = press(timing, args.duration)
            best = r if best is None or r.wall_time < best.wall_time else best
        out["cases"][timing] = {
            "wall_s": round(best.wall_time, 4),
            "real_time_factor": round(best.real_time_factor, 3),
            "us_per_step": round(1e6 * best.wall_time / (best.t.size - 1), 1),
            "final_normal_force_N": round(float(best.f_n[-1]), 6),
        }
        print(f"panda press, {timing:10s} controller: {best.real_time_factor:6.2f}x real time "
              f"({out['cases'][timing]['us_per_step']:.0f} us per 1 ms step), "
              f"final force {best.f_n[-1]:.4f} N")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, sort_keys=True)
            fh.write("\n")


if __name__ == "__main__":
    main()
