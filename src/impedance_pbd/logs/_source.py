"""Every supported demonstration source read into one canonical log.

Sources: the canonical CSV / CSV.gz / Parquet log (with a column map and
units for other names), ROS 1 bags, ROS 2 bags (sqlite3 or MCAP) and HDF5
files.  :class:`SourceOptions` holds what a source needs (topics, frames,
dataset paths, units, the sensor's frame, bias and tool weight); it can be
saved as a small TOML *log profile* (a ``[log]`` table with the same keys) and
reused with ``--profile``.  :func:`read_source` returns the canonical
:class:`DemonstrationLog` (uniformly sampled, SI, base frame, force on the
environment; ``qx,qy,qz,qw`` and ``tx,ty,tz`` when the source has them) and a
conversion report (what was read, rates, gaps, jitter, frames applied, bias
and tool weight removed).
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.defaults import GRAVITY
from impedance_pbd.errors import InputError, warn_input
from impedance_pbd.logs._align import Stream, align_streams
from impedance_pbd.logs._files import FORCE_UNITS, POSITION_UNITS, TIME_UNITS, read_log
from impedance_pbd.logs._frames import (
    compensate_wrench,
    estimate_tool,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
)
from impedance_pbd.logs._log import (
    MAX_GAP,
    ORIENTATION_COLUMNS,
    TORQUE_COLUMNS,
    DemonstrationLog,
    check_time,
    resample_uniform,
    unit_warnings,
)

__all__ = ["SourceOptions", "read_source", "source_kind", "load_profile", "profile_text",
           "report_lines", "parse_column_map"]


@dataclass(frozen=True)
class SourceOptions:
    """How to read a demonstration source (every field has a CLI option of the same name).

    Attributes
    ----------
    columns : dict of str to str, optional
        Column map: canonical name (``t, x, y, z, fx, fy, fz, qx, qy, qz, qw,
        tx, ty, tz``; for HDF5 also ``position, force, orientation, torque``)
        -> the source's name or dataset path.
    position_unit : {"m", "cm", "mm", "um"}
    time_unit : {"s", "ms", "us", "ns"}
    force_unit : {"N", "mN"}
    force_sign : {1, -1}
        +1: the force (wrench) in the source is the force on the
        environment; -1: the reaction on the robot, what an F/T sensor
        reports (``--force-is-reaction``).
    pose_topic, wrench_topic : str, optional
        Bag topics (PoseStamped / TransformStamped / TFMessage; WrenchStamped).
    joint_topic : str, optional
        A ``sensor_msgs/JointState`` topic, instead of ``pose_topic``: the pose
        from the joint positions through ``arm``'s kinematics.
    arm : str, optional
        With ``joint_topic``: ``laboratory``, ``simulation``, ``panda`` or a
        URDF file (:func:`impedance_pbd.logs._joints.load_arm`).
    ee_frame : str, optional
        The URDF arm's end-effector frame (``panda``: default ``panda_hand_tcp``).
    frames : (str, str), optional
        ``(base, tool)``: the frame pair of a TF topic; for a PoseStamped
        topic, the frame its poses must be in.
    stamp : {"header", "bag"}
        Message time: ``header.stamp`` or the bag's receive time.
    rate_hz : float, optional
        Grid rate, Hz (default: the fastest stream's); for an HDF5 source
        without a time dataset, its sampling rate.
    max_gap : float
        Longest dropout bridged, in intervals of the stream.
    wrench_frame : {"auto", "sensor", "base"}
        Frame of the force readings: ``sensor`` rotates them by the
        end-effector orientation and ``sensor_rotation``; ``auto`` (bags):
        ``base`` when the wrench's frame_id is the pose's base frame, else
        ``sensor``; tables and HDF5: ``base``.
    sensor_rotation : (4,) floats
        The sensor frame in the end-effector frame, ``qx,qy,qz,qw``.
    tool_point : (3,) floats
        The tool point (where the force acts) in the end-effector frame, m:
        the log's position is moved there and the torque taken about it.
    tool_mass : float or "estimate"
        Mass of the tool beyond the sensor, kg (0: no weight removed;
        ``estimate``: fitted on the free-motion samples, which needs several
        orientations there).
    centre_of_mass : (3,) floats
        The tool's centre of mass in the sensor frame, m (torques only).
    gravity : (3,) floats
        Gravity in the base frame, m/s^2.
    bias : "none", "auto" or (3,) floats
        Sensor bias, N (sensor frame): ``auto`` fits it on the free-motion samples.
    free_motion : (float, float)
        Window without contact, s from the log's start, for the bias and mass.
    demo : str, optional
        HDF5 demonstration group.
    """

    columns: dict[str, str] | None = None
    position_unit: str = "m"
    time_unit: str = "s"
    force_unit: str = "N"
    force_sign: int = 1
    pose_topic: str | None = None
    wrench_topic: str | None = None
    joint_topic: str | None = None
    arm: str | None = None
    ee_frame: str | None = None
    frames: tuple[str, str] | None = None
    stamp: str = "header"
    rate_hz: float | None = None
    max_gap: float = MAX_GAP
    wrench_frame: str = "auto"
    sensor_rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    tool_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tool_mass: float | str = 0.0
    centre_of_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: tuple[float, float, float] = GRAVITY
    bias: str | tuple[float, float, float] = "none"
    free_motion: tuple[float, float] = (0.0, 0.5)
    demo: str | None = None

    def __post_init__(self) -> None:
        def vec(name, n):
            v = getattr(self, name)
            try:
                a = tuple(float(x) for x in v)
            except (TypeError, ValueError):
                raise InputError(f"{name}: expected {n} numbers, got {v!r}") from None
            if len(a) != n or not all(math.isfinite(x) for x in a):
                raise InputError(f"{name}: expected {n} finite numbers, got {v!r}")
            object.__setattr__(self, name, a)

        for name, n in (("sensor_rotation", 4), ("tool_point", 3), ("centre_of_mass", 3),
                        ("gravity", 3), ("free_motion", 2)):
            vec(name, n)
        q = np.asarray(self.sensor_rotation)
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise InputError(f"sensor_rotation: expected a unit quaternion qx,qy,qz,qw, got "
                             f"{list(self.sensor_rotation)}")
        choices = (("position_unit", tuple(POSITION_UNITS)), ("time_unit", tuple(TIME_UNITS)),
                   ("force_unit", tuple(FORCE_UNITS)), ("stamp", ("header", "bag")),
                   ("wrench_frame", ("auto", "sensor", "base")))
        for name, allowed in choices:
            if getattr(self, name) not in allowed:
                raise InputError(f"{name}: expected one of {', '.join(allowed)}, got "
                                 f"{getattr(self, name)!r}")
        if self.force_sign not in (1, -1):
            raise InputError(f"force_sign: expected 1 or -1, got {self.force_sign!r}")
        if isinstance(self.bias, str):
            if self.bias not in ("none", "auto"):
                raise InputError(f"bias: expected none, auto or fx,fy,fz, got {self.bias!r}")
        else:
            vec("bias", 3)
        if isinstance(self.tool_mass, str):
            if self.tool_mass != "estimate":
                raise InputError(f"tool_mass: expected a mass in kg or 'estimate', got "
                                 f"{self.tool_mass!r}")
        elif not (math.isfinite(float(self.tool_mass)) and float(self.tool_mass) >= 0):
            raise InputError(f"tool_mass: expected a non-negative mass in kg, got "
                             f"{self.tool_mass!r}")
        if self.rate_hz is not None and not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InputError(f"rate_hz: expected a positive rate in Hz, got {self.rate_hz!r}")
        if not (math.isfinite(self.max_gap) and self.max_gap >= 1):
            raise InputError(f"max_gap: expected a number of intervals >= 1, got {self.max_gap!r}")
        lo, hi = self.free_motion
        if not (0 <= lo < hi):
            raise InputError(f"free_motion: expected START:END with 0 <= START < END (s), got "
                             f"{lo:g}:{hi:g}")
        if self.frames is not None:
            fr = tuple(str(f).lstrip("/") for f in self.frames)
            if len(fr) != 2 or not fr[0] or not fr[1]:
                raise InputError(f"frames: expected BASE:TOOL, got {self.frames!r}")
            object.__setattr__(self, "frames", fr)
        if self.joint_topic is not None and self.pose_topic is not None:
            raise InputError("joint_topic: the pose comes from a pose topic or from a joint "
                             "topic and the arm's kinematics, not both; give one of them")
        if self.joint_topic is not None and not self.arm:
            raise InputError("joint_topic: joint positions need the arm's kinematics: give "
                             "--arm (profile key arm): laboratory, simulation, panda or a "
                             "URDF file")
        if self.columns is not None:
            object.__setattr__(self, "columns", {str(k): str(v)
                                                 for k, v in dict(self.columns).items()})

    def replace(self, **changes: Any) -> SourceOptions:
        """A copy with the given fields changed (``None`` values are ignored)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


def parse_column_map(text: str, option: str = "--columns") -> dict[str, str]:
    """``"t=time,x=ee_x"`` -> ``{"t": "time", "x": "ee_x"}``.

    Parameters
    ----------
    text : str
    option : str
        Names the option in messages.

    Returns
    -------
    dict of str to str
    """
    out: dict[str, str] = {}
    for part in str(text).split(","):
        if not part.strip():
            continue
        k, sep, v = part.partition("=")
        if not sep or not k.strip() or not v.strip():
            raise InputError(f"{option}: expected NAME=SOURCE pairs separated by commas (e.g. "
                             f"t=time,x=ee_x), got {part.strip()!r}")
        if k.strip() in out:
            raise InputError(f"{option}: {k.strip()!r} is given twice")
        out[k.strip()] = v.strip()
    if not out:
        raise InputError(f"{option}: expected NAME=SOURCE pairs, got {text!r}")
    return out


_FIELDS = {f.name for f in dataclasses.fields(SourceOptions)}


def load_profile(path: str | os.PathLike) -> SourceOptions:
    """A log profile: a TOML file whose ``[log]`` table holds :class:`SourceOptions` keys.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    SourceOptions
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p}: cannot read the log profile: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read the log profile ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not valid TOML ({' '.join(str(exc).split())})") from None
    extra = sorted(set(data) - {"log"})
    if extra or not isinstance(data.get("log"), dict):
        raise InputError(f"{p}: expected one [log] table, got "
                         f"{', '.join(extra) if extra else 'none'}")
    tab = dict(data["log"])
    unknown = sorted(set(tab) - _FIELDS - {"force_is_reaction"})
    if unknown:
        raise InputError(f"{p}: [log] unknown key(s) {', '.join(unknown)}; expected some of "
                         f"{', '.join(sorted(_FIELDS))}")
    if "force_is_reaction" in tab:
        v = tab.pop("force_is_reaction")
        if not isinstance(v, bool):
            raise InputError(f"{p}: [log] force_is_reaction: expected true or false")
        tab.setdefault("force_sign", -1 if v else 1)
    try:
        return SourceOptions(**tab)
    except InputError as exc:
        raise InputError(f"{p}: [log] {exc}") from None
    except TypeError as exc:
        raise InputError(f"{p}: [log] {exc}") from None


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f'"{k}" = {_toml_value(x)}' for k, x in v.items()) + " }"
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def profile_text(opts: SourceOptions) -> str:
    """The options as a log profile (TOML), only the fields that differ from the defaults.

    Parameters
    ----------
    opts : SourceOptions

    Returns
    -------
    str
        TOML text with a ``[log]`` table.
    """
    default = SourceOptions()
    lines = ["# impedance-pbd log profile (impedance-pbd convert/identify/plan --profile FILE)",
             "[log]"]
    for f in dataclasses.fields(SourceOptions):
        v = getattr(opts, f.name)
        if v is None or v == getattr(default, f.name):
            continue
        lines.append(f"{f.name} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def source_kind(path: str | os.PathLike) -> str:
    """``"bag"``, ``"hdf5"`` or ``"table"`` (CSV / CSV.gz / Parquet) from the name or bytes.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    str
    """
    from impedance_pbd.logs._hdf5 import is_hdf5
    from impedance_pbd.logs._ros import is_bag

    if is_bag(path):
        return "bag"
    if is_hdf5(path):
        return "hdf5"
    return "table"


@dataclass
class _Raw:
    t: np.ndarray
    position: np.ndarray
    force: np.ndarray
    orientation: np.ndarray | None = None
    torque: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    wrench_frame: str = "base"
    frame_id: str | None = None
    report: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _read_table(path, opts: SourceOptions) -> _Raw:
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_log(path, columns=opts.columns, position_unit=opts.position_unit,
                       time_unit=opts.time_unit, force_unit=opts.force_unit)
    extra = dict(log.extra)
    q = log.orientation
    tq = None
    for c in ORIENTATION_COLUMNS:
        extra.pop(c, None)
    if all(c in extra for c in TORQUE_COLUMNS):
        tq = np.column_stack([extra.pop(c) for c in TORQUE_COLUMNS])
    frame = "base" if opts.wrench_frame == "auto" else opts.wrench_frame
    rep = {"kind": "table", "columns": opts.columns or {}, "samples_read": log.n_samples}
    notes = [str(w.message) for w in caught]
    return _Raw(log.t, log.position, log.force, q, tq, extra, frame, None, rep,
                [n for n in notes if not n.endswith("(the log's positions are in m)")
                 and "too slow for contact dynamics" not in n])


def _read_hdf5(path, opts: SourceOptions) -> _Raw:
    from impedance_pbd.logs._hdf5 import read_hdf5_arrays

    demo, a = read_hdf5_arrays(path, opts.demo, opts.columns or {})
    src = f"{path}:{demo}"

    def vec(name: str, comps: tuple[str, ...], required: bool):
        if name in a:
            return a[name]
        if all(c in a for c in comps):
            return np.column_stack([a[c] for c in comps])
        if required:
            raise InputError(f"{src}: no {name} dataset; give --columns {name}=PATH (or "
                             f"{','.join(c + '=PATH' for c in comps)})")
        return None

    pos = vec("position", tuple(AXIS_NAMES), True) * POSITION_UNITS[opts.position_unit]
    frc = vec("force", ("fx", "fy", "fz"), True) * FORCE_UNITS[opts.force_unit]
    q = vec("orientation", ORIENTATION_COLUMNS, False)
    tq = vec("torque", TORQUE_COLUMNS, False)
    n = pos.shape[0]
    if "t" in a:
        t = a["t"] * TIME_UNITS[opts.time_unit]
    elif opts.rate_hz is not None:
        t = np.arange(n) / opts.rate_hz
    else:
        raise InputError(f"{src}: no time dataset; give --columns t=PATH or --rate HZ")
    if q is not None:
        q = quat_normalize(q, src)
    rep = {"kind": "hdf5", "demo": demo, "datasets": opts.columns or {}, "samples_read": int(n)}
    notes: list[str] = []
    for name, arr in (("t", t), ("position", pos), ("force", frc)):
        bad = np.nonzero(~np.all(np.isfinite(arr.reshape(n, -1)), axis=1))[0]
        if len(bad):
            raise InputError(f"{src}: row {int(bad[0])} of {name}: expected finite numbers")
    if np.any(np.diff(t) <= 0):
        i = int(np.nonzero(np.diff(t) <= 0)[0][0]) + 1
        raise InputError(f"{src}: row {i} of t: expected strictly increasing time, got "
                         f"{t[i]!r} after {t[i - 1]!r}")
    grid = check_time(t, src, lambda i: f"row {i}")
    if grid is not None:
        extra = {f"q{j}": q[:, j] for j in range(4)} if q is not None else {}
        if tq is not None:
            extra.update({f"tq{j}": tq[:, j] for j in range(3)})
        t, pos, frc, ex, note = resample_uniform(t, pos, frc, extra, src, lambda i: f"row {i}")
        notes.append(note)
        if q is not None:
            q = quat_normalize(np.column_stack([ex[f"q{j}"] for j in range(4)]), src)
        if tq is not None:
            tq = np.column_stack([ex[f"tq{j}"] for j in range(3)])
    frame = "base" if opts.wrench_frame == "auto" else opts.wrench_frame
    return _Raw(t, pos, frc, q, tq, {}, frame, None, rep, notes)


def _seconds(stamps_ns: np.ndarray, origin: int) -> np.ndarray:
    """``(stamps_ns - origin) * 1e-9`` as float64, computed in chunks over the same memory.

    Parameters
    ----------
    stamps_ns : array of int64, shape (n,)
        Stamps, ns; overwritten (the result is a float64 view of the same buffer).
    origin : int
        ns.

    Returns
    -------
    array of float64, shape (n,)
        s from ``origin``, bit for bit as ``(stamps_ns - origin) * 1e-9``.
    """
    st = np.ascontiguousarray(stamps_ns, dtype=np.int64)
    if not st.flags.writeable or st.base is not None and not st.flags.owndata:
        st = st.copy()
    out = st.view(np.float64)
    from impedance_pbd.logs._align import CHUNK

    for c0 in range(0, st.size, CHUNK):
        c = slice(c0, min(st.size, c0 + CHUNK))
        out[c] = (st[c] - origin) * 1e-9  # the right side is computed before it is written
    return out


def _scaled(a: np.ndarray, scale: float) -> np.ndarray:
    """``a * scale`` (a new array), or ``a`` itself when ``scale`` is 1 (the same values)."""
    return a if scale == 1.0 else a * scale


def _bag_streams(path, opts: SourceOptions):
    """The pose and wrench streams of a bag, as read: stamps (ns), signals, frame ids."""
    from impedance_pbd.logs._ros import (
        list_topics,
        open_bag,
        read_joints_and_wrench,
        read_pose_and_wrench,
    )

    if not (opts.pose_topic or opts.joint_topic) or not opts.wrench_topic:
        have = ", ".join(f"{ti.topic} ({ti.msgtype})" for ti in list_topics(path, frames=False))
        missing = " and ".join(o for o, v in (
            ("--pose-topic (or --joint-topic with --arm)", opts.pose_topic or opts.joint_topic),
            ("--wrench-topic", opts.wrench_topic)) if not v)
        raise InputError(f"{path}: a bag needs {missing} (it has {have or 'no topics'})")
    assert opts.wrench_topic is not None  # checked just above
    if opts.joint_topic is None:
        assert opts.pose_topic is not None  # checked just above
        with open_bag(path) as reader:
            return read_pose_and_wrench(reader, path, opts.pose_topic, opts.wrench_topic,
                                        opts.frames, opts.stamp)
    from impedance_pbd.logs._joints import load_arm

    assert opts.arm is not None  # SourceOptions requires an arm with joint_topic
    arm = load_arm(opts.arm, opts.ee_frame)
    if opts.frames is not None and opts.frames[0] != arm.base_frame:
        raise InputError(f"--frames: the {arm.name} arm gives the pose in its base frame "
                         f"{arm.base_frame!r}; frame {opts.frames[0]!r} does not exist there")
    with open_bag(path) as reader:  # one pass when both layouts are fixed
        (st_p, q, _jframe), wrench = read_joints_and_wrench(
            reader, path, opts.joint_topic, arm.joint_names, opts.wrench_topic, opts.stamp)
    pos, quat = arm.poses(q)
    return (st_p, pos, quat, arm.base_frame), wrench


def _read_bag(path, opts: SourceOptions) -> _Raw:
    (st_p, pos, quat, base), (st_w, frc, tq, wframe) = _bag_streams(path, opts)
    pose_name = opts.pose_topic or opts.joint_topic
    assert pose_name is not None and opts.wrench_topic is not None  # _bag_streams checked
    scale_p = POSITION_UNITS[opts.position_unit]
    scale_f = FORCE_UNITS[opts.force_unit]
    origin = int(min(st_p[0], st_w[0]))
    # seconds from the origin, written over the integer stamps (no second copy of a stream)
    sp = Stream(pose_name, _seconds(st_p, origin),
                {"position": _scaled(pos, scale_p), "orientation": quat})
    sw = Stream(opts.wrench_topic, _seconds(st_w, origin),
                {"force": _scaled(frc, scale_f), "torque": _scaled(tq, scale_f)})
    del st_p, pos, quat, st_w, frc, tq
    streams = [sp, sw]
    del sp, sw
    # orientation and torque column by column: the log's extra columns without a copy
    try:
        tg, v, stats = align_streams(streams, opts.rate_hz, opts.max_gap,
                                     columns=("orientation", "torque"))
    except InputError as exc:  # no overlap, a dropout: name the bag too
        raise InputError(f"{path}: {exc}") from None
    del streams
    frame = opts.wrench_frame
    if frame == "auto":
        frame = "base" if wframe.lstrip("/") == base.lstrip("/") else "sensor"
    rep = {"kind": "bag", "t_origin_ns": origin, "streams": [s.to_dict() for s in stats],
           "pose_topic": opts.pose_topic, "wrench_topic": opts.wrench_topic,
           "pose_frame": base, "wrench_frame_id": wframe, "stamp": opts.stamp}
    if opts.joint_topic is not None:
        rep.update({"joint_topic": opts.joint_topic, "arm": opts.arm,
                    "ee_frame": opts.ee_frame})
    notes = []
    for s in stats:
        if s.jitter > 0.01:
            notes.append(f"{path}: {s.name}: stamps jitter by up to {s.jitter:.1%} of its "
                         f"{1e3 / s.rate_hz:.4g} ms interval (largest gap {s.largest_gap * 1e3:.4g}"
                         f" ms); aligned by interpolation")
    return _Raw(tg, v["position"], v["force"], v["orientation"], v["torque"], {}, frame,
                base or None, rep, notes)


def _own(a: np.ndarray, shape: tuple[int, int]) -> bool:
    """Whether results may be written over ``a`` (writeable float64 of that shape)."""
    return (isinstance(a, np.ndarray) and a.shape == shape and a.dtype == np.float64
            and a.flags.writeable)


@dataclass
class _Sensor:
    """The sensor model of one source: frames, sign, gravity, bias and tool (appendix D.1)."""

    raw: _Raw
    sensor: bool  # the wrench is in the sensor frame (else the base frame)
    q_fs: np.ndarray  # sensor frame in the end-effector frame, (4,)
    g: np.ndarray  # gravity, base frame, m/s^2
    sign: int
    com: np.ndarray  # tool's centre of mass, sensor frame, m
    win: np.ndarray  # free-motion samples, (n,) bool
    bias: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mass: float = 0.0
    spread: float | None = None
    t_bias: np.ndarray | None = None

    def rot_s(self, sel) -> np.ndarray:
        """The sensor frame in the base frame at the samples ``sel``, shape (m, 3, 3)."""
        if self.sensor:
            assert self.raw.orientation is not None  # a sensor-frame wrench needs it (checked)
            return quat_to_matrix(quat_multiply(self.raw.orientation[sel], self.q_fs))
        m = self.raw.t[sel].shape[0]
        return np.broadcast_to(np.eye(3), (m, 3, 3))


def _read_raw(path: Path, opts: SourceOptions) -> _Raw:
    """Step 1: the source's signals as read (:class:`_Raw`), by its kind."""
    kind = source_kind(path)
    if not path.exists() and not os.path.lexists(path):
        raise InputError(f"{path}: cannot read: no such file")
    return {"bag": _read_bag, "hdf5": _read_hdf5, "table": _read_table}[kind](path, opts)


def _sensor_model(raw: _Raw, opts: SourceOptions, src: str) -> _Sensor:
    """Step 2: the sensor's frames; the bias and tool mass fitted or given (appendix D.1)."""
    needs_q = raw.wrench_frame == "sensor" or any(opts.tool_point)
    if needs_q and raw.orientation is None:
        what = ("the wrench is in the sensor frame" if raw.wrench_frame == "sensor"
                else "--tool-point is set")
        raise InputError(f"{src}: {what} but the source has no end-effector orientation "
                         f"(qx,qy,qz,qw); give the orientation or --wrench-frame base")
    lo, hi = opts.free_motion
    sm = _Sensor(raw=raw, sensor=raw.wrench_frame == "sensor",
                 q_fs=np.asarray(opts.sensor_rotation), g=np.asarray(opts.gravity),
                 sign=int(opts.force_sign), com=np.asarray(opts.centre_of_mass),
                 win=(raw.t - raw.t[0] >= lo) & (raw.t - raw.t[0] <= hi),
                 mass=0.0 if opts.tool_mass == "estimate" else float(opts.tool_mass))
    win = sm.win
    if opts.bias == "auto" or opts.tool_mass == "estimate":
        if win.sum() < 10:
            raise InputError(f"{src}: free_motion window {lo:g}-{hi:g} s holds {int(win.sum())} "
                             f"samples; expected at least 10 for the bias / tool mass")
        m_given = None if opts.tool_mass == "estimate" else sm.mass
        sm.mass, b_fit, sm.spread = estimate_tool(raw.force[win], sm.rot_s(win), sm.g, sm.sign,
                                                  m_given)
        if opts.bias == "auto":
            sm.bias = b_fit
        if opts.tool_mass == "estimate" and sm.spread < 5.0:
            raw.notes.append(f"{src}: the sensor's orientation varies by {sm.spread:.2g} deg in "
                             f"the free-motion window: the tool mass cannot be told from the "
                             f"bias (both removed as one offset); give --tool-mass for a tool "
                             f"that turns")
    elif not isinstance(opts.bias, str):
        sm.bias = np.asarray(opts.bias, dtype=float)
    if raw.torque is not None and opts.bias == "auto":
        # the torque bias: the free-motion torque less the tool weight's moment
        w_s = -sm.sign * sm.mass * np.einsum("nji,j->ni", sm.rot_s(win), sm.g)
        sm.t_bias = (raw.torque[win] - np.cross(sm.com, w_s)).mean(axis=0)
    return sm


def _compensate(sm: _Sensor, opts: SourceOptions):
    """Step 3: the wrench in the base frame, bias and weight removed; the tool point.

    Returns ``(position (n, 3), force (n, 3), extra)`` with the orientation and
    torque as extra columns.  Applied in chunks (bounded temporaries on
    hour-long recordings) and written over the readings when the source's
    arrays are its own (bags, HDF5): each chunk is read before it is written,
    and a second copy of the recording is never held.
    """
    from impedance_pbd.logs._align import CHUNK

    raw = sm.raw
    n = raw.t.size
    R_fs = quat_to_matrix(sm.q_fs) if sm.sensor else np.eye(3)
    tool_s = R_fs.T @ np.asarray(opts.tool_point)  # tool point in the sensor frame
    force = raw.force if _own(raw.force, (n, 3)) else np.empty((n, 3))
    torque = None if raw.torque is None else (
        raw.torque if _own(raw.torque, (n, 3)) else np.empty((n, 3)))
    pos = raw.position if not any(opts.tool_point) else np.empty((n, 3))
    for c0 in range(0, n, CHUNK):
        c = slice(c0, min(n, c0 + CHUNK))
        f_c, t_c = compensate_wrench(raw.force[c], sm.rot_s(c), sm.sign, sm.bias, sm.mass, sm.g,
                                     None if raw.torque is None else raw.torque[c], sm.t_bias,
                                     tool_s, sm.com)
        force[c] = f_c
        if torque is not None:
            torque[c] = t_c
        if any(opts.tool_point):
            assert raw.orientation is not None  # --tool-point needs it (checked)
            pos[c] = raw.position[c] + quat_to_matrix(raw.orientation[c]) @ np.asarray(
                opts.tool_point)
    # release the raw arrays (the compensated copies replace them)
    raw.force = None  # type: ignore[assignment]  # not read after this point
    raw.torque = None
    extra = dict(raw.extra)
    if raw.orientation is not None:
        for j, col in enumerate(ORIENTATION_COLUMNS):
            extra[col] = np.ascontiguousarray(raw.orientation[:, j])
        raw.orientation = None
    if torque is not None:
        for j, col in enumerate(TORQUE_COLUMNS):
            extra[col] = np.ascontiguousarray(torque[:, j])
    return pos, force, extra


def _conversion_report(raw: _Raw, sm: _Sensor, opts: SourceOptions, log: DemonstrationLog,
                       src: str, notes: list[str]) -> dict[str, Any]:
    """Step 4: what was read and done, JSON-able (see :func:`read_source`)."""
    report = dict(raw.report)
    report.update({
        "source": src,
        "units": {"position": opts.position_unit, "time": opts.time_unit,
                  "force": opts.force_unit},
        "grid": {"rate_hz": 1.0 / log.sample_time, "n_samples": log.n_samples,
                 "t_start": float(log.t[0]), "t_end": float(log.t[-1])},
        "frames": {"base": raw.frame_id, "wrench": raw.wrench_frame,
                   "sensor_rotation": list(opts.sensor_rotation),
                   "tool_point": list(opts.tool_point),
                   "orientation": log.orientation is not None},
        "force_sign": sm.sign,
        "bias": {"mode": opts.bias if isinstance(opts.bias, str) else "given",
                 "force": sm.bias.tolist(),
                 "torque": None if sm.t_bias is None else sm.t_bias.tolist()},
        "tool_mass": {"mode": "estimate" if opts.tool_mass == "estimate" else "given",
                      "kg": sm.mass, "orientation_spread_deg": sm.spread},
        "free_motion": list(opts.free_motion),
        "columns_out": list(log.columns()),
        "notes": notes,
    })
    return report


def read_source(path: str | os.PathLike, opts: SourceOptions | None = None
                ) -> tuple[DemonstrationLog, dict[str, Any]]:
    """Read any supported source into the canonical log, with a conversion report.

    Parameters
    ----------
    path : str or path-like
        ``.csv``, ``.csv.gz``, ``.parquet``, ``.bag``, ``.mcap``, a ROS 2 bag
        directory, or ``.h5``/``.hdf5``.
    opts : SourceOptions, optional

    Returns
    -------
    log : DemonstrationLog
        Uniformly sampled, SI, base frame, force on the environment; the
        orientation (``qx..qw``) and the torque about the tool point
        (``tx..tz``, N m, base frame) as extra columns when the source has them.
    report : dict
        What was read and done (JSON-able): ``kind``, ``source``, streams or
        columns, ``grid`` (rate, samples, span), ``frames``, ``force_sign``,
        ``bias``, ``tool_mass``, ``notes``.

    Raises
    ------
    InputError
        One line naming the source and the topic, frame, dataset, column or
        option at fault.

    Warns
    -----
    InputWarning
        Jittered or resampled stamps, likely unit mistakes, contact inside
        the free-motion window.
    """
    opts = opts or SourceOptions()
    path = Path(path)
    src = str(path)
    raw = _read_raw(path, opts)
    sm = _sensor_model(raw, opts, src)
    pos, force, extra = _compensate(sm, opts)
    notes = list(raw.notes)
    win = sm.win
    if win.sum() >= 2 and (opts.bias == "auto" or sm.mass):
        resid = float(np.max(np.linalg.norm(force[win], axis=1)))
        if resid > 0.5:
            lo, hi = opts.free_motion
            notes.append(f"{src}: after removing the bias and tool weight the force still "
                         f"reaches {resid:.3g} N in the free-motion window {lo:g}-{hi:g} s: "
                         f"contact there, or a wrong --tool-mass / --sensor-rotation?")
    notes += unit_warnings(raw.t, pos, src)
    log = DemonstrationLog(t=raw.t, position=pos, force=force, extra=extra, source=src,
                           notes=tuple(notes))
    for note in notes:
        warn_input(note)
    return log, _conversion_report(raw, sm, opts, log, src, notes)


def report_lines(report: dict[str, Any]) -> list[str]:
    """The conversion report as short human-readable lines."""
    out = [f"source {report['source']} ({report['kind']})"]
    for s in report.get("streams", []):
        out.append(f"  {s['name']}: {s['messages']} messages, {s['rate_hz']:.2f} Hz, "
                   f"jitter {s['jitter']:.1%}, largest gap {s['largest_gap_s'] * 1e3:.3g} ms "
                   f"at t = {s['largest_gap_at']:.3f} s")
    if report.get("demo"):
        out.append(f"  demonstration {report['demo']}: {report['samples_read']} rows")
    if report.get("columns"):
        out.append("  columns " + ",".join(f"{k}={v}" for k, v in report["columns"].items()))
    g = report["grid"]
    out.append(f"  grid {g['rate_hz']:.6g} Hz, {g['n_samples']} samples, "
               f"{g['t_start']:.4f}-{g['t_end']:.4f} s")
    u = report["units"]
    out.append(f"  units in: position {u['position']}, time {u['time']}, force {u['force']}")
    f = report["frames"]
    out.append(f"  frames: base {f['base'] or '(as given)'}, wrench in the {f['wrench']} frame"
               + (f", sensor rotation {f['sensor_rotation']}" if f["wrench"] == "sensor" else "")
               + (f", tool point {f['tool_point']} m" if any(f["tool_point"]) else "")
               + ("" if f["orientation"] else ", no orientation"))
    out.append(f"  force sign {report['force_sign']:+d} ("
               + ("reaction on the robot, negated" if report["force_sign"] < 0
                  else "force on the environment") + ")")
    b = report["bias"]
    m = report["tool_mass"]
    out.append(f"  bias {b['mode']}: [{', '.join(f'{v:.4g}' for v in b['force'])}] N; "
               f"tool mass {m['mode']}: {m['kg']:.4g} kg"
               + (f" (orientation spread {m['orientation_spread_deg']:.3g} deg)"
                  if m["orientation_spread_deg"] is not None else ""))
    out.append("  columns out: " + ",".join(report["columns_out"]))
    return out
