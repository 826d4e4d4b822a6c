"""``impedance-pbd plan``: a replay plan from a recorded demonstration log."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from impedance_pbd.cli._output import add_output_options, configure
from impedance_pbd.cli._source import add_source_options

__all__ = ["register"]

_log = logging.getLogger("impedance_pbd.cli")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="identify a recorded log and write its replay plan",
        description="Read a demonstration log (t,x,y,z,fx,fy,fz), identify its contact "
                    "impedance and write plan.csv, plan.json and identification.json for a "
                    "Cartesian impedance controller.  Identification, design and gain "
                    "settings come from a task scenario (its [identification], [design] and "
                    "[replay] tables).")
    p.add_argument("log", metavar="SOURCE", nargs="+",
                   help="CSV, CSV.gz or Parquet demonstration log, or a recording (.bag, .mcap, "
                        "ROS 2 bag directory, .h5; see the source options)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--scenario", default="wipe-laboratory", metavar="NAME|FILE",
                   help="task scenario with the settings (default: %(default)s)")
    p.add_argument("--robot", metavar="NAME|none", default=None,
                   help="the arm the plan is for, named in plan.json (default: the scenario's "
                        "arm for a canonical log, --arm's for a JointState recording, none for "
                        "another bag or HDF5 recording); inertia_scaling (one per joint) is "
                        "kept for the scenario's arm only, omitted for any other")
    p.add_argument("--rotational-stiffness", type=float, default=None, metavar="NM_PER_RAD",
                   help="rotational stiffness written with the per-phase gains (default none)")
    p.add_argument("--rotational-damping", type=float, default=None, metavar="NMS_PER_RAD",
                   help="rotational damping written with the per-phase gains (default none)")
    add_source_options(p)
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="several logs or a directory of logs (a fleet): worker processes "
                        "(default: every core); one folder DIR/<log>/ each and DIR/fleet.csv")
    p.add_argument("--primitives", action="store_true",
                   help="also write primitives.json: the plan as movement primitives (an approach "
                        "and a task DMP, the stiffness schedule and force offset along the phase "
                        "variable), which 'replay --start/--shift' uses to replay from another "
                        "start or on a moved surface (beyond the thesis)")
    p.add_argument("--friction-compensation", action="store_true",
                   help="identify the Coulomb and viscous friction along the surface and lead "
                        "the constrained setpoints by the drag over the tangential stiffness, "
                        "f_fric/k_p, so the controller supplies it (beyond the thesis; default "
                        "off: the thesis's (F.4) setpoints)")
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from impedance_pbd.pipeline._fleet import fleet_dispatch

    if (rc := fleet_dispatch(args, run)) is not None:  # several logs: one folder each
        return rc
    from impedance_pbd._io import check_out_dir, staged_dir, write_json
    from impedance_pbd.cli._source import read_source, source_inputs
    from impedance_pbd.pipeline import load_task, plan_from_log
    from impedance_pbd.pipeline._build import task_robot
    from impedance_pbd.pipeline._replay import check_plan_reach

    check_out_dir(args.out, [*source_inputs(args), args.scenario])  # SOURCE, --profile, URDF
    configure(args)
    task = load_task(args.scenario)
    log, report = read_source(args)  # any source, the force sign and sensor options applied
    _log.info(f"read {log.n_samples} samples ({log.duration:.3g} s) from {args.log}")
    if args.friction_compensation:
        from impedance_pbd.pipeline._friction import friction_plan_from_log

        ident, plan = friction_plan_from_log(task, log, check_reach=False)
    else:
        ident, plan = plan_from_log(task, log, check_reach=False)
    for w in ident.warnings:
        _log.warning("%s", w)
    robot = _plan_robot(args, report, plan.robot)
    # a plan for the task's arm (its inertia scaling kept) must be in that arm's reach, as
    # 'replay' checks; a recording from another arm is planned for that arm (or none)
    if robot == plan.robot:
        check_plan_reach(plan, task_robot(task), args.log)  # the same check as 'replay'
    elif robot is not None:
        _log.warning(f"plan.json: inertia_scaling omitted: the scenario designs it for the "
                     f"{plan.robot} arm's joints, not for {robot}")
    plan = _for_source(plan, log, report, args, robot)
    prims = None
    if args.primitives:
        from impedance_pbd.pipeline._primitives import encode_plan, plan_motion

        prims = encode_plan(plan, plan_motion(task, log, plan))
        _log.info(f"movement primitives: nominal rollout within "
                 f"{prims.reproduction_error() * 1e3:.3g} mm of the plan")
    with staged_dir(Path(args.out), [*source_inputs(args), args.scenario]) as stage:
        if prims is not None:
            from impedance_pbd.pipeline._primitives import write_primitives

            write_primitives(prims, stage / "primitives.json")
        plan.write(stage)
        _write_robot_formats(plan, stage)
        write_json(stage / "identification.json", ident.to_dict())
    for c in plan.contacts:
        _log.info(f"constrained phase {c['start']:.3f}-{c['end']:.3f} s, normal "
                 f"{[round(float(v), 4) for v in c['normal']]}")
    _log.info(f"wrote {Path(args.out) / 'plan.csv'} ({plan.t.size} samples at "
             f"{1.0 / plan.sample_time:.0f} Hz)")
    return 0


def _plan_robot(args, report, designed: str | None) -> str | None:
    """The arm plan.json names: ``--robot``, else the scenario's arm for a canonical log,
    the ``--arm`` of a JointState recording, or none (issue 10, README "plan.json")."""
    if args.robot is not None:
        return None if args.robot.lower() == "none" else args.robot
    if report.get("kind") == "table":
        return designed
    if report.get("arm"):
        from impedance_pbd.logs._joints import arm_name

        return arm_name(report["arm"])
    return None


def _for_source(plan, log, report, args, robot):
    """Robot name, frame and orientation of the plan from the source and the options."""
    from impedance_pbd.errors import InputError
    from impedance_pbd.pipeline._plan import for_robot

    for name in ("rotational_stiffness", "rotational_damping"):
        v = getattr(args, name)
        if v is not None and not v >= 0:
            raise InputError(f"--{name.replace('_', '-')}: expected a number >= 0, got {v!r}")
    return for_robot(plan, log, robot, (report.get("frames") or {}).get("base") or None,
                     args.rotational_stiffness, args.rotational_damping)


def _write_robot_formats(plan, stage) -> None:
    """plan_gains.yaml, and the MCAP export when rosbags is installed."""
    import importlib.util

    mcap = importlib.util.find_spec("rosbags") is not None
    plan.write_robot_formats(stage, mcap=mcap)
    if not mcap:
        _log.info("note: no MCAP export (pip install 'impedance-pbd[robot]' for rosbags)")
