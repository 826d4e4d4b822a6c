"""The source options shared by ``convert``, ``identify``, ``plan`` and ``replay``.

:func:`add_source_options` adds them to a command's parser (standard library
only, so ``--help`` stays fast); :func:`read_source` turns the parsed
arguments into :class:`impedance_pbd.logs.SourceOptions` (a ``--profile``
file first, then every option given on the command line over it) and reads
the source.  Every option has the name of the profile key with ``-`` for ``_``.
"""

from __future__ import annotations

import argparse

__all__ = ["add_source_options", "read_source", "source_options", "source_inputs"]

_UNSET = None


def add_source_options(parser: argparse.ArgumentParser) -> None:
    """Add the source-selection, unit, frame and sensor options to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    g = parser.add_argument_group(
        "source (CSV/Parquet with other names, ROS 1/2 bags, MCAP, HDF5)",
        "what to read and how; the same keys in a TOML log profile's [log] table "
        "(--profile FILE); options given here override the profile")
    g.add_argument("--profile", metavar="FILE", default=None,
                   help="TOML log profile with a [log] table of these options")
    g.add_argument("--columns", metavar="MAP", default=None,
                   help="column map, e.g. t=time,x=ee_x,y=ee_y,z=ee_z,fx=Fx,fy=Fy,fz=Fz "
                        "(orientation qx..qw, torque tx..tz; HDF5: dataset paths, with "
                        "position=..., force=..., orientation=..., torque=... for (n, k) arrays)")
    g.add_argument("--position-unit", choices=("m", "cm", "mm", "um"), default=_UNSET,
                   help="unit of the positions in the source (default m)")
    g.add_argument("--time-unit", choices=("s", "ms", "us", "ns"), default=_UNSET,
                   help="unit of the time column in the source (default s)")
    g.add_argument("--force-unit", choices=("N", "mN"), default=_UNSET,
                   help="unit of the forces in the source (default N)")
    g.add_argument("--force-sign", type=int, choices=(1, -1), default=_UNSET,
                   dest="force_sign",
                   help="+1 (default): the source's force is the force applied to the "
                        "environment; -1: it is the reaction on the robot (an F/T sensor's "
                        "reading), negate it; the same as --force-is-reaction")
    g.add_argument("--force-is-reaction", action="store_const", const=-1, dest="force_sign",
                   help="the sensor reports the force on the robot (= --force-sign -1)")
    g.add_argument("--pose-topic", metavar="TOPIC", default=None,
                   help="bag topic of the end-effector pose (PoseStamped, TransformStamped "
                        "or TFMessage)")
    g.add_argument("--wrench-topic", metavar="TOPIC", default=None,
                   help="bag topic of the F/T wrench (WrenchStamped)")
    g.add_argument("--joint-topic", metavar="TOPIC", default=None,
                   help="bag topic of sensor_msgs/JointState, instead of --pose-topic: the pose "
                        "from the joint positions through --arm's kinematics (joints matched "
                        "by name)")
    g.add_argument("--arm", metavar="NAME|URDF", default=None,
                   help="the arm of --joint-topic: laboratory or simulation (the thesis arms, "
                        "joints joint1, joint2), panda, or a URDF file")
    g.add_argument("--ee-frame", metavar="NAME", default=None,
                   help="end-effector frame of a URDF arm (panda: default panda_hand_tcp)")
    g.add_argument("--frames", metavar="BASE:TOOL", default=None,
                   help="frame pair of a TF pose topic (chained through the tree and "
                        "/tf_static); for a PoseStamped topic, the frame its poses must be in")
    g.add_argument("--stamp", choices=("header", "bag"), default=_UNSET,
                   help="message time: header.stamp (default) or the bag's receive time")
    g.add_argument("--rate", metavar="HZ", type=float, default=None, dest="rate_hz",
                   help="rate of the uniform grid the streams are aligned on (default: the "
                        "fastest stream's); HDF5 without a time dataset: its sampling rate")
    g.add_argument("--max-gap", metavar="N", type=float, default=None,
                   help="longest dropout bridged, in intervals of the stream (default 3.5)")
    g.add_argument("--wrench-frame", choices=("auto", "sensor", "base"), default=_UNSET,
                   help="frame of the force readings (auto: bags, from the wrench's frame_id; "
                        "tables and HDF5, base)")
    g.add_argument("--sensor-rotation", metavar="Q", default=None,
                   help="the sensor frame in the end-effector frame: qx,qy,qz,qw or "
                        "rpy:ROLL,PITCH,YAW in degrees (default identity)")
    g.add_argument("--tool-point", metavar="X,Y,Z", default=None,
                   help="tool point in the end-effector frame, m: the log's position is moved "
                        "there and the torque taken about it (default 0,0,0)")
    g.add_argument("--tool-mass", metavar="KG|estimate", default=None,
                   help="tool mass beyond the sensor, kg, or 'estimate' from the free-motion "
                        "samples (default 0: no weight removed)")
    g.add_argument("--centre-of-mass", metavar="X,Y,Z", default=None,
                   help="the tool's centre of mass in the sensor frame, m (torques only)")
    g.add_argument("--gravity", metavar="GX,GY,GZ", default=None,
                   help="gravity in the base frame, m/s^2 (default 0,0,-9.81)")
    g.add_argument("--bias", metavar="none|auto|FX,FY,FZ", default=None,
                   help="sensor bias, N: none (default), auto (the mean of the free-motion "
                        "samples, tool weight removed) or given")
    g.add_argument("--free-motion", metavar="START:END", default=None,
                   help="window without contact, s from the start, for --bias auto and "
                        "--tool-mass estimate (default 0:0.5)")
    g.add_argument("--demo", metavar="GROUP", default=None,
                   help="HDF5: the demonstration's group (e.g. data/demo_0)")


def _floats(text: str | None, n: int, option: str, sep: str = ","):
    from impedance_pbd.errors import InputError

    if text is None:
        return None
    try:
        v = tuple(float(x) for x in str(text).split(sep))
    except ValueError:
        v = ()
    if len(v) != n:
        raise InputError(f"{option}: expected {n} numbers separated by {sep!r}, got {text!r}")
    return v


def source_options(args: argparse.Namespace):
    """The :class:`~impedance_pbd.logs.SourceOptions` of parsed arguments (profile first).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed with :func:`add_source_options`.

    Returns
    -------
    impedance_pbd.logs.SourceOptions
    """
    from impedance_pbd.errors import InputError
    from impedance_pbd.logs import SourceOptions, load_profile, parse_column_map
    from impedance_pbd.logs._frames import parse_quaternion

    base = load_profile(args.profile) if getattr(args, "profile", None) else SourceOptions()
    frames = None
    if args.frames is not None:
        a, sep, b = str(args.frames).partition(":")
        if not sep or not a.strip() or not b.strip():
            raise InputError(f"--frames: expected BASE:TOOL, got {args.frames!r}")
        frames = (a.strip(), b.strip())
    tool_mass = None
    if args.tool_mass is not None:
        if args.tool_mass == "estimate":
            tool_mass = "estimate"
        else:
            tool_mass = _floats(args.tool_mass, 1, "--tool-mass")[0]
    bias = None
    if args.bias is not None:
        bias = args.bias if args.bias in ("none", "auto") else _floats(args.bias, 3, "--bias")
    changes = dict(
        columns=parse_column_map(args.columns) if args.columns is not None else None,
        position_unit=args.position_unit, time_unit=args.time_unit, force_unit=args.force_unit,
        force_sign=args.force_sign, pose_topic=args.pose_topic, wrench_topic=args.wrench_topic,
        joint_topic=args.joint_topic, arm=args.arm, ee_frame=args.ee_frame,
        frames=frames, stamp=args.stamp, rate_hz=args.rate_hz, max_gap=args.max_gap,
        wrench_frame=args.wrench_frame,
        sensor_rotation=(tuple(parse_quaternion(args.sensor_rotation, "--sensor-rotation"))
                         if args.sensor_rotation is not None else None),
        tool_point=_floats(args.tool_point, 3, "--tool-point"), tool_mass=tool_mass,
        centre_of_mass=_floats(args.centre_of_mass, 3, "--centre-of-mass"),
        gravity=_floats(args.gravity, 3, "--gravity"), bias=bias,
        free_motion=_floats(args.free_motion, 2, "--free-motion", ":"), demo=args.demo)
    try:
        return base.replace(**changes)
    except InputError as exc:
        msg = str(exc)
        field = msg.split(":", 1)[0]
        if field in changes and changes[field] is not None:
            msg = "--" + field.replace("_", "-").replace("rate-hz", "rate") + msg[len(field):]
        raise InputError(msg) from None


def read_source(args: argparse.Namespace, path: str | None = None):
    """Read the command's SOURCE with its source options.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed with :func:`add_source_options`; ``args.log`` is the source
        unless ``path`` is given.
    path : str, optional

    Returns
    -------
    log : impedance_pbd.logs.DemonstrationLog
    report : dict
        The conversion report (:func:`impedance_pbd.logs.read_source`).
    """
    from impedance_pbd.logs import read_source as _read

    return _read(args.log if path is None else path, source_options(args))


def source_inputs(args: argparse.Namespace) -> list[str]:
    """The files the source options read: SOURCE, the ``--profile`` and a URDF ``--arm``.

    The URDF may be named by ``--arm`` or by the profile's ``arm`` key (an
    unreadable profile is left to the reader to report).

    An output directory may not lie inside one of them nor overwrite one
    (:func:`impedance_pbd._io.check_out_dir`, :func:`impedance_pbd._io.staged_dir`).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed with :func:`add_source_options`.

    Returns
    -------
    list of str
    """
    import os

    out = [args.log]
    if getattr(args, "profile", None):
        out.append(args.profile)
    arm = getattr(args, "arm", None)
    if not arm and getattr(args, "profile", None):
        from impedance_pbd.errors import InputError
        from impedance_pbd.logs import load_profile

        try:
            arm = load_profile(args.profile).arm
        except InputError:
            arm = None  # read_source names the profile and what is wrong with it
    if arm and os.path.isfile(arm):
        out.append(arm)
    return out
