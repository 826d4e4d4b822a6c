"""Reading and aligning a long bag: time and memory, extrapolated to one hour.

Writes ROS 2 MCAP bags (pose 500 Hz with jitter, wrench 1 kHz in a rotated
sensor frame, :func:`impedance_pbd.logs.write_recording`) of a few durations,
then reads each in a fresh process with ``read_source`` (topics decoded, both
streams aligned onto a 1 kHz grid, sensor frame, bias and tool weight
applied) and records that process's CPU time (``time.process_time``: the
machine is shared, so wall time is also given but not fitted), its peak
resident memory (``VmHWM`` of ``/proc/self/status``, which starts afresh at
``exec``; ``getrusage``'s ``ru_maxrss`` does not: a child of a process that
has written a large bag inherits that process's high-water mark, which is
what an earlier version of this benchmark reported) and, with
``--tracemalloc``, the peak of Python's traced allocations (numpy's arrays
included; slows the reader several times).  Bags are written in their own
process too.  The one-hour figure (3.6 M wrench + 1.8 M pose messages) is a
linear fit over the durations measured, stated as an extrapolation;
``--durations 3600`` measures it.

``--joint-states ARM`` records the pose as ``sensor_msgs/JointState`` at
500 Hz instead (``laboratory``: the thesis arm's two joints, the pose from its
closed-form kinematics (C.1)-(C.3) for all samples at once; ``panda``: seven
joints and two finger joints, the pose from the URDF chain's joint placements
composed with numpy for all samples at once) and reads it with
``--joint-topic --arm``.

    python benchmarks/bench_bag.py [--durations 30,60,120] [--bag-dir DIR] [--json PATH]
                                   [--figure PNG] [--tracemalloc] [--joint-states ARM]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

_READ = r"""
import json, sys, time, warnings
t0 = time.perf_counter()
arm = sys.argv[2] or None
trace = len(sys.argv) > 3
if trace:
    import tracemalloc
    tracemalloc.start()
from impedance_pbd.logs import SourceOptions, read_source
from impedance_pbd.logs._synthetic import RecordingSpec


def hwm_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


s = RecordingSpec()
pose = dict(joint_topic="/joint_states", arm=arm) if arm else dict(pose_topic=s.pose_topic)
opts = SourceOptions(**pose, wrench_topic=s.wrench_topic, force_sign=-1,
                     sensor_rotation=s.sensor_rotation, tool_mass=s.tool_mass, bias="auto")
before = hwm_mb()
t1, c1 = time.perf_counter(), time.process_time()
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    log, rep = read_source(sys.argv[1], opts)
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({"read_s": t2 - t1, "cpu_s": c2 - c1, "import_s": t1 - t0,
                  "samples": log.n_samples, "peak_rss_mb": hwm_mb(), "rss_before_mb": before,
                  "tracemalloc_peak_mb": tracemalloc.get_traced_memory()[1] / 1e6 if trace
                  else None,
                  "messages": sum(x["messages"] for x in rep["streams"])}))
"""

_WRITE = r"""
import sys
sys.path.insert(0, sys.argv[3])
from bench_bag import recording_spec, synthetic_log
from impedance_pbd.logs import write_recording
arm = sys.argv[4] or None
write_recording(synthetic_log(float(sys.argv[1]), arm), sys.argv[2], "mcap", recording_spec(arm))
"""


def synthetic_log(duration: float, arm: str | None = None):
    """A 1 kHz press-and-wipe-like log of ``duration`` s (periodic, bounded).

    With ``arm``, it also holds that arm's joint positions (columns named by
    :func:`recording_spec`) on a periodic path, from which a JointState
    recording takes its pose (the log's own positions are then unused).
    """
    from impedance_pbd.logs import DemonstrationLog

    t = np.arange(int(duration * 1000) + 1) * 1e-3
    x = 0.3 + 0.05 * np.sin(2 * np.pi * 0.2 * t)
    z = -0.4 + 0.01 * np.sin(2 * np.pi * 0.1 * t)
    fz = -np.maximum(0.0, 8.0 * np.sin(2 * np.pi * 0.1 * t))
    pos = np.column_stack([x, np.zeros_like(t), z])
    frc = np.column_stack([0.1 * fz, np.zeros_like(t), fz])
    extra = {}
    if arm == "laboratory":
        extra = {"theta1": 0.3 + 0.2 * np.sin(2 * np.pi * 0.2 * t),
                 "theta2": 0.8 + 0.3 * np.sin(2 * np.pi * 0.1 * t)}
    elif arm == "panda":
        from impedance_pbd.robots import panda

        a = panda()
        for j, name in enumerate(a.joint_names):
            extra[name] = a.home[j] + 0.15 * np.sin(2 * np.pi * (0.05 + 0.02 * j) * t)
    elif arm is not None:
        raise SystemExit(f"--joint-states: expected laboratory or panda, got {arm!r}")
    return DemonstrationLog(t=t, position=pos, force=frc, source="bench", extra=extra)


def recording_spec(arm: str | None = None):
    """The recording: PoseStamped, or JointState of ``arm`` at 500 Hz."""
    from impedance_pbd.logs import RecordingSpec

    if arm is None:
        return RecordingSpec()
    cols = ("theta1", "theta2") if arm == "laboratory" else ()
    return RecordingSpec(pose_type="JointState", pose_topic="/joint_states", arm=arm,
                         joint_columns=cols)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--durations", default="30,60,120",
                    help="bag durations to measure, s (default %(default)s)")
    ap.add_argument("--json", metavar="PATH", default=None, help="write the figures as JSON")
    ap.add_argument("--figure", metavar="PNG", default=None, help="plot time and memory")
    ap.add_argument("--bag-dir", metavar="DIR", default=None,
                    help="keep the bags there and reuse those already written")
    ap.add_argument("--tracemalloc", action="store_true",
                    help="also the peak of traced allocations (slower reading)")
    ap.add_argument("--joint-states", metavar="ARM", choices=("laboratory", "panda"),
                    default=None, help="the pose as sensor_msgs/JointState of this arm "
                                       "(laboratory or panda) instead of PoseStamped")
    args = ap.parse_args(argv)
    durations = [float(v) for v in args.durations.split(",")]
    rows = []
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    here = str(Path(__file__).resolve().parent)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(args.bag_dir or tmp)
        root.mkdir(parents=True, exist_ok=True)
        for d in durations:
            path = root / (f"bag_{int(d)}" if args.joint_states is None
                           else f"bag_{args.joint_states}_{int(d)}")
            t0 = time.perf_counter()
            if not (path / "metadata.yaml").exists():
                subprocess.run([sys.executable, "-c", _WRITE, str(d), str(path), here,
                                args.joint_states or ""], check=True, env=env)
            w = time.perf_counter() - t0
            out = subprocess.run([sys.executable, "-c", _READ, str(path),
                                  args.joint_states or ""]
                                 + (["trace"] if args.tracemalloc else []),
                                 capture_output=True, text=True, check=True, env=env)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            r.update(duration_s=d, write_s=w,
                     bag_mb=sum(f.stat().st_size for f in path.rglob("*")) / 1e6)
            rows.append(r)
            tm = (f", traced peak {r['tracemalloc_peak_mb']:.0f} MB"
                  if r["tracemalloc_peak_mb"] is not None else "")
            print(f"{d:7.0f} s bag: {r['messages']:8d} messages, {r['bag_mb']:.1f} MB; read and "
                  f"aligned in {r['cpu_s']:.2f} s CPU ({r['read_s']:.2f} s wall), peak RSS "
                  f"{r['peak_rss_mb']:.0f} MB (before reading {r['rss_before_mb']:.0f} MB){tm}"
                  f" (written in {w:.1f} s)", flush=True)
    d = np.array([r["duration_s"] for r in rows])
    ts = np.array([r["cpu_s"] for r in rows])
    mem = np.array([r["peak_rss_mb"] for r in rows])
    if d.size >= 2:
        ct = np.polyfit(d, ts, 1)
        cm = np.polyfit(d, mem, 1)
    else:  # one duration: proportional
        ct = cm = None
    if ct is not None:
        hour = {"cpu_s": float(np.polyval(ct, 3600.0)),
                "peak_rss_mb": float(np.polyval(cm, 3600)),
                "per_message_us": float(ct[0] / 1500.0 * 1e6)}
        kind = "pose" if args.joint_states is None else f"{args.joint_states} JointState"
        print(f"one hour (3.6 M wrench + 1.8 M {kind} messages), extrapolated linearly from "
              f"{', '.join(f'{v:g}' for v in d)} s: {hour['cpu_s']:.0f} s CPU, "
              f"{hour['peak_rss_mb']:.0f} MB peak ({hour['per_message_us']:.2f} us CPU per "
              f"message); targets 60 s, 1000 MB")
    else:
        hour = None
    result = {"rows": rows, "one_hour_extrapolated": hour, "joint_states": args.joint_states,
              "targets": {"cpu_s": 60, "peak_rss_mb": 1000}}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    if args.figure and ct is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
        xs = np.linspace(0, 3600, 50)
        a1.plot(d / 60, ts, "o", label="measured")
        a1.plot(xs / 60, np.polyval(ct, xs), "--", label="linear extrapolation")
        a1.axhline(60, color="r", lw=0.8, label="target 60 s")
        a1.set(xlabel="bag duration (min)", ylabel="read + align, CPU (s)")
        a1.legend(fontsize=8)
        a2.plot(d / 60, mem, "o")
        a2.plot(xs / 60, np.polyval(cm, xs), "--")
        a2.axhline(1000, color="r", lw=0.8)
        a2.set(xlabel="bag duration (min)", ylabel="peak RSS, VmHWM (MB)")
        what = ("500 Hz pose" if args.joint_states is None
                else f"500 Hz {args.joint_states} JointState")
        fig.suptitle(f"MCAP bag, 1 kHz wrench + {what}, one core", fontsize=10)
        fig.tight_layout()
        fig.savefig(args.figure, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
