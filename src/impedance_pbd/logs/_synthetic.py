"""A robot's recording made from a canonical log: what a real set-up would have logged.

:func:`write_recording` turns a :class:`DemonstrationLog` (e.g. the demo's own,
or a MuJoCo log) into a ROS 1 bag, a ROS 2 bag (sqlite3 or MCAP) or an HDF5
file as a robot with an F/T sensor records it: the end-effector pose on its
own topic at ``pose_rate`` Hz with ROS-like stamp jitter, the wrench on
another at ``wrench_rate`` Hz in a sensor frame rotated against the
end-effector, with the tool's weight and a sensor bias in it and the sign of
an F/T sensor (the reaction on the robot).  The log's orientation is used
when it has one; otherwise the tool is made to turn about ``y`` by
``tilt_amplitude`` (so a tool mass can be told from the bias).  With
``pose_type="JointState"`` the pose topic holds the arm's joint positions
instead (``sensor_msgs/JointState``, from the log's joint columns, in reverse
order and with an extra gripper joint, as a real ``/joint_states`` has them),
and the sensor turns with the arm's own end-effector orientation.  It is the
test data of the readers, the README's worked example and the benchmark.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from impedance_pbd.defaults import GRAVITY
from impedance_pbd.errors import InputError
from impedance_pbd.logs._frames import quat_multiply, quat_to_matrix, slerp
from impedance_pbd.logs._log import DemonstrationLog

__all__ = ["RecordingSpec", "write_recording", "recording_orientation"]


@dataclass(frozen=True)
class RecordingSpec:
    """How the synthetic robot records (see the module docstring).

    Attributes
    ----------
    pose_rate, wrench_rate : float
        Hz.
    pose_jitter, wrench_jitter : float
        Standard deviation of the stamp jitter, s (clipped at 3 sigma, stamps
        kept increasing).
    epoch_ns : int
        Absolute stamp of the log's ``t = 0`` (a ROS clock), ns.
    sensor_rotation : (4,) floats
        Sensor frame in the end-effector frame, ``qx,qy,qz,qw``.
    tool_mass : float
        kg.
    gravity : (3,) floats
        m/s^2, base frame.
    bias : (3,) floats
        Sensor-frame force bias, N.
    torque_bias : (3,) floats
        N m.
    tilt_amplitude : float
        rad: the tool's rotation about y (when the log has no orientation).
    base_frame, tool_frame, sensor_frame : str
    pose_topic, wrench_topic : str
    pose_type : {"PoseStamped", "TFMessage", "JointState"}
    arm : str, optional
        JointState: the arm (``laboratory``, ``simulation``, ``panda`` or a URDF file).
    ee_frame : str, optional
        JointState: the URDF arm's end-effector frame.
    joint_columns : tuple of str
        JointState: the log's extra columns that hold the arm's joint positions
        (rad), in the arm's joint order (default: the arm's joint names).
    seed : int
    """

    pose_rate: float = 500.0
    wrench_rate: float = 1000.0
    pose_jitter: float = 1e-4
    wrench_jitter: float = 2e-5
    epoch_ns: int = 1_700_000_000_000_000_000
    sensor_rotation: tuple[float, float, float, float] = (0.1830127, 0.1830127, 0.6830127,
                                                          0.6830127)
    tool_mass: float = 0.35
    gravity: tuple[float, float, float] = GRAVITY
    bias: tuple[float, float, float] = (0.8, -0.5, 1.2)
    torque_bias: tuple[float, float, float] = (0.02, -0.01, 0.005)
    tilt_amplitude: float = 0.35
    base_frame: str = "base"
    tool_frame: str = "tool"
    sensor_frame: str = "ft_sensor"
    pose_topic: str = "/robot/ee_pose"
    wrench_topic: str = "/ft/wrench"
    pose_type: str = "PoseStamped"
    arm: str | None = None
    ee_frame: str | None = None
    joint_columns: tuple[str, ...] = ()
    seed: int = 0


def recording_orientation(log: DemonstrationLog, t: np.ndarray, spec: RecordingSpec
                          ) -> np.ndarray:
    """The tool's orientation at times ``t`` (s), shape (n, 4): the log's, or a turn about y."""
    if log.orientation is not None:
        return slerp(t, log.t, log.orientation)
    a = spec.tilt_amplitude * np.sin(2 * np.pi * 0.4 * np.asarray(t)) + 0.2
    return np.column_stack([np.zeros_like(a), np.sin(a / 2), np.zeros_like(a), np.cos(a / 2)])


def _stamps(t0: float, t1: float, rate: float, jitter: float, rng) -> np.ndarray:
    n = int(np.floor((t1 - t0) * rate)) + 1
    t = t0 + np.arange(n) / rate
    if jitter > 0:
        t = t + np.clip(rng.normal(0.0, jitter, n), -3 * jitter, 3 * jitter)
        t = np.maximum.accumulate(t)
        t[1:] = np.maximum(t[1:], t[:-1] + 1e-7)
    return t[(t >= t0) & (t <= t1)]


def _joints(log: DemonstrationLog, spec: RecordingSpec):
    """The arm and the log's joint trajectory (n, dof), rad, for a JointState recording."""
    from impedance_pbd.logs._joints import load_arm

    if not spec.arm:
        raise InputError("RecordingSpec: pose_type JointState needs arm")
    arm = load_arm(spec.arm, spec.ee_frame)
    cols = spec.joint_columns or arm.joint_names
    if len(cols) != len(arm.joint_names) or any(c not in log.extra for c in cols):
        raise InputError(f"RecordingSpec: joint_columns {list(cols)}: expected "
                         f"{len(arm.joint_names)} columns of the log (it has "
                         f"{', '.join(log.extra)})")
    return arm, np.column_stack([log.extra[c] for c in cols])


def _signals(log: DemonstrationLog, spec: RecordingSpec):
    rng = np.random.default_rng(spec.seed)
    tp = _stamps(log.t[0], log.t[-1], spec.pose_rate, spec.pose_jitter, rng)
    tw = _stamps(log.t[0], log.t[-1], spec.wrench_rate, spec.wrench_jitter, rng)
    if spec.pose_type == "JointState":
        arm, qj = _joints(log, spec)
        # the joints at the pose stamps; pos holds them (the message's positions)
        pos = np.column_stack([np.interp(tp, log.t, qj[:, j]) for j in range(qj.shape[1])])
        q_p = None
        q_w = arm.poses(np.column_stack([np.interp(tw, log.t, qj[:, j])
                                         for j in range(qj.shape[1])]))[1]
    else:
        pos = np.column_stack([np.interp(tp, log.t, log.position[:, j]) for j in range(3)])
        q_p = recording_orientation(log, tp, spec)
        q_w = recording_orientation(log, tw, spec)
    f = np.column_stack([np.interp(tw, log.t, log.force[:, j]) for j in range(3)])
    R_s = quat_to_matrix(quat_multiply(q_w, np.asarray(spec.sensor_rotation)))
    g = np.asarray(spec.gravity)
    # reaction convention (sign -1): F_s = b + m R_s^T g - R_s^T f
    F_s = (np.asarray(spec.bias) + spec.tool_mass * np.einsum("nji,j->ni", R_s, g)
           - np.einsum("nji,nj->ni", R_s, f))
    T_s = np.tile(np.asarray(spec.torque_bias, float), (tw.size, 1))
    return tp, pos, q_p, tw, F_s, T_s


def write_recording(log: DemonstrationLog, path: str | os.PathLike, fmt: str,
                    spec: RecordingSpec | None = None) -> Path:
    """Write ``log`` as a robot's recording.

    Parameters
    ----------
    log : DemonstrationLog
        Canonical log (force on the environment, base frame).
    path : str or path-like
        ``.bag`` (ROS 1), a directory (ROS 2, ``fmt`` ``sqlite3`` or ``mcap``)
        or ``.h5`` (HDF5: ``demos/demo_0/{t,ee_pos,ee_quat,ft_force,ft_torque}``
        at the wrench rate, the pose interpolated onto the wrench stamps).
    fmt : {"ros1", "sqlite3", "mcap", "hdf5"}
    spec : RecordingSpec, optional

    Returns
    -------
    Path
    """
    spec = spec or RecordingSpec()
    path = Path(path)
    if path.exists():
        raise InputError(f"{path}: exists already; a recording is written to a new path")
    signals = _signals(log, spec)
    if fmt == "hdf5":
        _write_hdf5(path, spec, *signals)
    else:
        _write_bag(path, fmt, spec, *signals)
    return path


def _write_hdf5(path: Path, spec: RecordingSpec, tp: np.ndarray, pos: np.ndarray,
                q_p: np.ndarray, tw: np.ndarray, F_s: np.ndarray, T_s: np.ndarray) -> None:
    """The HDF5 layout of :func:`write_recording` (the pose interpolated onto the wrench
    stamps)."""
    import h5py

    if spec.pose_type == "JointState":
        raise InputError("RecordingSpec: pose_type JointState is for bags, not HDF5")
    pos_w = np.column_stack([np.interp(tw, tp, pos[:, j]) for j in range(3)])
    q_w = slerp(tw, tp, q_p)
    with h5py.File(path, "w") as h:
        g = h.create_group("demos/demo_0")
        g["t"] = tw
        g["ee_pos"] = pos_w
        g["ee_quat"] = q_w
        g["ft_force"] = F_s
        g["ft_torque"] = T_s
        h.create_group("demos/demo_1")["t"] = tw[:10]


def _write_bag(path: Path, fmt: str, spec: RecordingSpec, tp: np.ndarray, pos: np.ndarray,
               q_p: np.ndarray, tw: np.ndarray, F_s: np.ndarray, T_s: np.ndarray) -> None:
    """A ROS 1 bag or a ROS 2 bag (sqlite3 or MCAP) of :func:`write_recording`: the pose
    topic (``spec.pose_type``) and the wrench topic, in stamp order."""
    from rosbags.typesys import Stores, get_typestore

    ros1 = fmt == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Point, Quat, Vec = (T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"],
                        T["geometry_msgs/msg/Vector3"])

    def header(t: float, frame: str, seq: int):
        ns = spec.epoch_ns + int(round(t * 1e9))
        stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        if ros1:
            return Header(seq=seq, stamp=stamp, frame_id=frame), ns
        return Header(stamp=stamp, frame_id=frame), ns

    msgs = []
    names: tuple[str, ...] = ()
    if spec.pose_type == "JointState":
        names = tuple(_arm_names(spec)[::-1]) + ("gripper_finger_joint",)
    for k in range(tp.size):
        h, ns = header(tp[k], spec.base_frame, k)
        if spec.pose_type == "JointState":
            h, ns = header(tp[k], "", k)
            m = T["sensor_msgs/msg/JointState"](
                header=h, name=list(names), position=np.append(pos[k, ::-1], 0.01),
                velocity=np.zeros(0), effort=np.zeros(0))
            typ = "sensor_msgs/msg/JointState"
        elif spec.pose_type == "PoseStamped":
            m = T["geometry_msgs/msg/PoseStamped"](
                header=h, pose=T["geometry_msgs/msg/Pose"](
                    position=Point(x=pos[k, 0], y=pos[k, 1], z=pos[k, 2]),
                    orientation=Quat(x=q_p[k, 0], y=q_p[k, 1], z=q_p[k, 2], w=q_p[k, 3])))
            typ = "geometry_msgs/msg/PoseStamped"
        else:
            tr = T["geometry_msgs/msg/TransformStamped"](
                header=h, child_frame_id=spec.tool_frame, transform=T[
                    "geometry_msgs/msg/Transform"](
                    translation=Vec(x=pos[k, 0], y=pos[k, 1], z=pos[k, 2]),
                    rotation=Quat(x=q_p[k, 0], y=q_p[k, 1], z=q_p[k, 2], w=q_p[k, 3])))
            m = T["tf2_msgs/msg/TFMessage"](transforms=[tr])
            typ = "tf2_msgs/msg/TFMessage"
        msgs.append((ns + 300_000, spec.pose_topic, typ, m))
    for k in range(tw.size):
        h, ns = header(tw[k], spec.sensor_frame, k)
        m = T["geometry_msgs/msg/WrenchStamped"](
            header=h, wrench=T["geometry_msgs/msg/Wrench"](
                force=Vec(x=F_s[k, 0], y=F_s[k, 1], z=F_s[k, 2]),
                torque=Vec(x=T_s[k, 0], y=T_s[k, 1], z=T_s[k, 2])))
        msgs.append((ns + 100_000, spec.wrench_topic, "geometry_msgs/msg/WrenchStamped", m))
    msgs.sort(key=lambda r: r[0])
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    writer: Any  # rosbag1 or rosbag2 Writer
    if ros1:
        from rosbags.rosbag1 import Writer as W1

        writer = W1(path)
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as W2

        plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}.get(fmt)
        if plugin is None:
            raise InputError(f"fmt: expected ros1, sqlite3, mcap or hdf5, got {fmt!r}")
        writer = W2(path, version=9, storage_plugin=plugin)
    with writer:
        conns = {}
        for _ns, topic, typ, _m in msgs:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, typ, typestore=ts)
        for ns, topic, typ, m in msgs:
            writer.write(conns[topic], ns, ser(m, typ))


def _arm_names(spec: RecordingSpec) -> tuple[str, ...]:
    """The joint names of ``spec.arm`` (the JointState's names)."""
    from impedance_pbd.logs._joints import load_arm

    assert spec.arm is not None  # a JointState recording names its arm (checked by the spec)
    return load_arm(spec.arm, spec.ee_frame).joint_names
