"""ROS 1 bags, ROS 2 bags (sqlite3 and MCAP) through ``rosbags`` (no ROS installation).

Read: the end-effector pose from ``geometry_msgs/msg/PoseStamped``,
``geometry_msgs/msg/TransformStamped`` or ``tf2_msgs/msg/TFMessage`` (a frame
pair ``BASE:TOOL``, chained through the tree and ``/tf_static``), or joint
positions from ``sensor_msgs/msg/JointState`` (matched to an arm's joints by
name; the pose then comes from the arm's kinematics, :mod:`._joints`), the F/T
wrench from ``geometry_msgs/msg/WrenchStamped``.  Each stream keeps its own
stamps (``header.stamp`` by default, or the bag's receive time); alignment,
frames and the sensor's corrections are applied by
:func:`impedance_pbd.logs.read_source`.

Fixed-layout messages (a PoseStamped or WrenchStamped whose ``frame_id``
does not change) are decoded in bulk with numpy from the raw CDR / ROS 1
bytes; the first and last message of each topic are checked against
``rosbags``' own deserializer, and any other layout goes through it message by
message.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impedance_pbd.errors import InputError
from impedance_pbd.logs._frames import quat_multiply, quat_normalize, quat_to_matrix, slerp

#: Bytes read from a bag at a time by the stream readers.
_BLOCK = 65536

__all__ = ["TopicInfo", "list_topics", "is_bag", "read_pose_stream", "read_wrench_stream",
           "read_pose_and_wrench", "read_joint_stream", "read_joints_and_wrench",
           "POSE_TYPES", "WRENCH_TYPES", "JOINT_TYPES", "open_bag"]

POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped",
              "tf2_msgs/msg/TFMessage")
WRENCH_TYPES = ("geometry_msgs/msg/WrenchStamped",)
JOINT_TYPES = ("sensor_msgs/msg/JointState",)


def _require_rosbags():
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise InputError("reading ROS bags needs the 'rosbags' package: pip install "
                         "'impedance-pbd[robot]'") from None


def is_bag(path: str | os.PathLike) -> bool:
    """A ROS 1 ``.bag``, an ``.mcap`` file, or a ROS 2 bag directory (``metadata.yaml``)."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").exists()
    return p.suffix.lower() in (".bag", ".mcap", ".db3")


def open_bag(path: str | os.PathLike):
    """An opened ``rosbags.highlevel.AnyReader`` (use as a context manager), or InputError."""
    _require_rosbags()
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: cannot read: no such file or directory")
    if p.suffix.lower() == ".db3" and (p.parent / "metadata.yaml").exists():
        p = p.parent
    try:
        reader = AnyReader([p], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for corrupt bags
        msg = " ".join(str(exc).split())[:160]
        raise InputError(f"{p}: cannot read as a ROS bag: {msg or type(exc).__name__}") from None
    return _Opened(reader)


class _Opened:
    """An open AnyReader as a context manager that closes it."""

    def __init__(self, reader) -> None:
        self.reader = reader

    def __enter__(self):
        return self.reader

    def __exit__(self, *exc) -> None:
        self.reader.close()


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: name, message type, count, rate (Hz), span (s), frames, joints."""

    topic: str
    msgtype: str
    count: int
    rate_hz: float | None
    t_start: float | None
    t_end: float | None
    frames: tuple[str, ...] = ()
    joints: tuple[str, ...] = ()

    def line(self) -> str:
        rate = f"{self.rate_hz:9.2f} Hz" if self.rate_hz else "        - Hz"
        fr = f"  frames: {', '.join(self.frames)}" if any(self.frames) else ""
        js = f"  joints: {', '.join(self.joints)}" if self.joints else ""
        return f"{self.topic:32s} {self.msgtype:40s} {self.count:9d} {rate}{fr}{js}"


def list_topics(path: str | os.PathLike, frames: bool = True) -> list[TopicInfo]:
    """What a bag holds: per topic its type, message count and rate (from receive times).

    Parameters
    ----------
    path : str or path-like
        ``.bag``, ``.mcap`` or a ROS 2 bag directory.
    frames : bool
        Also list the frame pairs (``parent->child``) of TF and TransformStamped topics,
        the ``frame_id`` of stamped messages and the joint names of JointState topics
        (reads those topics' messages).

    Returns
    -------
    list of TopicInfo
    """
    with open_bag(path) as reader:
        out = []
        for conn_topic, conns in _by_topic(reader.connections).items():
            msgtype = conns[0].msgtype
            stamps = np.fromiter((ts for _c, ts, _r in reader.messages(connections=conns)),
                                 dtype=np.int64)
            n = int(stamps.size)
            rate = t0 = t1 = None
            if n >= 2:
                span = (stamps[-1] - stamps[0]) * 1e-9
                rate = (n - 1) / span if span > 0 else None
            if n:
                t0, t1 = stamps[0] * 1e-9, stamps[-1] * 1e-9
            fr: tuple[str, ...] = ()
            joints: tuple[str, ...] = ()
            if frames and n and msgtype in JOINT_TYPES:
                names: dict[str, None] = {}
                for _c, _ts, raw in _limit(reader.messages(connections=conns), 100):
                    names.update(dict.fromkeys(reader.deserialize(raw, msgtype).name))
                joints = tuple(names)
            if frames and n and msgtype in ("tf2_msgs/msg/TFMessage",
                                            "geometry_msgs/msg/TransformStamped"):
                pairs: set[str] = set()
                for _c, _ts, raw in _limit(reader.messages(connections=conns), 2000):
                    msg = reader.deserialize(raw, msgtype)
                    tfs = msg.transforms if hasattr(msg, "transforms") else [msg]
                    pairs.update(f"{x.header.frame_id}->{x.child_frame_id}" for x in tfs)
                fr = tuple(sorted(pairs))
            elif frames and n and "header" in getattr(_type(reader, msgtype),
                                                      "__dataclass_fields__", {}):
                _c, _ts, raw = next(iter(reader.messages(connections=conns)))
                fr = (reader.deserialize(raw, msgtype).header.frame_id,)
            out.append(TopicInfo(conn_topic, msgtype, n, rate, t0, t1, fr, joints))
        return out


def _limit(it: Iterable, n: int):
    for k, v in enumerate(it):
        if k >= n:
            break
        yield v


def _type(reader, msgtype: str):
    try:
        return reader.typestore.types[msgtype]
    except KeyError:
        return None


def _by_topic(connections) -> dict[str, list]:
    out: dict[str, list] = {}
    for c in connections:
        out.setdefault(c.topic, []).append(c)
    return dict(sorted(out.items()))


def _topic(reader, topic: str, path, allowed: tuple[str, ...], what: str):
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(f"{t} ({cs[0].msgtype})" for t, cs in _by_topic(reader.connections)
                         .items())
        raise InputError(f"{path}: no topic {topic!r} in the bag (it has {have or 'no topics'});"
                         f" 'impedance-pbd topics {path}' lists them")
    msgtype = conns[0].msgtype
    if msgtype not in allowed:
        raise InputError(f"{path}: topic {topic!r} holds {msgtype}, which cannot give {what}; "
                         f"expected {' or '.join(allowed)}")
    return conns, msgtype


def _stamps_ns(sec: np.ndarray, nsec: np.ndarray) -> np.ndarray:
    return sec.astype(np.int64) * 1_000_000_000 + nsec.astype(np.int64)


class _Fixed:
    """Accumulates fixed-layout stamped messages and decodes them with numpy in blocks.

    The decoded stamps and values go straight into arrays preallocated for
    ``capacity`` messages (the bag's count for the topic; grown by half when
    it is exceeded, trimmed at the end), so a long recording holds its
    messages once, as numbers, and at most one block of raw bytes.  ``add``
    returns ``False`` once the layout is not fixed (different sizes, a
    changing frame_id, big-endian CDR); the caller then uses the slow path.

    Parameters
    ----------
    is2 : bool
        ROS 2 CDR (else ROS 1 serialization).
    n_values : int
        Float64 values after the header (7 for a pose, 6 for a wrench).
    capacity : int
        Messages expected.
    keep_recv : bool
        Also keep the bag's receive times (``--stamp bag``).
    block : int
        Messages decoded at a time.
    """

    def __init__(self, is2: bool, n_values: int, capacity: int = 0, keep_recv: bool = True,
                 block: int = _BLOCK) -> None:
        self.is2, self.n_values, self.block = is2, n_values, block
        self.first: bytes | None = None
        self.last: bytes | None = None
        self.size = self.data_at = self.strlen = 0
        self.frame = ""
        cap = max(int(capacity), 16)
        self.stamps = np.empty(cap, np.int64)
        self.recv = np.empty(cap if keep_recv else 0, np.int64)
        self.vals = np.empty((cap, n_values))
        self.keep_recv = keep_recv
        self.n = 0  # messages decoded into the arrays
        self.buf = bytearray()
        self.pending: list[int] = []  # receive times of the messages in buf
        self.ok = True

    def _layout(self, raw: bytes) -> bool:
        self.first = bytes(raw)
        self.size = size = len(raw)
        if size < 16 or (self.is2 and self.first[:2] != b"\x00\x01"):  # little-endian CDR
            return False
        self.strlen = n = int(np.frombuffer(self.first, "<u4", 1, 12)[0])
        text = self.first[16:16 + n]
        if self.is2:
            self.data_at = 4 + -(-(16 + n - 4) // 8) * 8
            text = text.rstrip(b"\x00")
        else:
            self.data_at = 16 + n
        self.frame = text.decode("utf-8", "replace")
        return self.data_at + 8 * self.n_values == size

    def add(self, ts: int, raw) -> bool:
        if not self.ok:
            return False
        if self.first is None and not self._layout(raw):
            self.ok = False
        elif len(raw) != self.size:
            self.ok = False
        else:
            self.buf += raw
            self.pending.append(ts)
            self.last = raw
            if len(self.pending) >= self.block:
                self.ok = self._flush()
        return self.ok

    def _grow(self, need: int) -> None:
        cap = max(need, self.stamps.size + self.stamps.size // 2)
        self.stamps = np.resize(self.stamps, cap)
        self.vals = np.resize(self.vals, (cap, self.n_values))
        if self.keep_recv:
            self.recv = np.resize(self.recv, cap)

    def _flush(self) -> bool:
        m = len(self.pending)
        if not m:
            return True
        a = np.frombuffer(self.buf, dtype=np.uint8).reshape(m, self.size)
        n = self.strlen
        if np.any(a[:, 12:16 + n] != a[0, 12:16 + n]):
            return False  # frame_id changes
        i0, i1 = self.n, self.n + m
        if i1 > self.stamps.size:
            self._grow(i1)
        sec = a[:, 4:8].copy().view("<i4")[:, 0]
        nsec = a[:, 8:12].copy().view("<u4")[:, 0]
        self.stamps[i0:i1] = _stamps_ns(sec, nsec)
        self.vals[i0:i1] = a[:, self.data_at:self.data_at + 8 * self.n_values].copy().view("<f8")
        if self.keep_recv:
            self.recv[i0:i1] = self.pending
        self.n = i1
        del a  # releases the export of buf, which can then be cleared
        self.buf.clear()
        self.pending.clear()
        return True

    def finish(self, reader, msgtype: str):
        """``(stamp_ns, recv_ns, values, frame_id)``, or ``None`` for the slow path.

        ``recv_ns`` is empty unless ``keep_recv``.
        """
        if not self.ok or not self._flush():
            return None
        if self.first is None:
            e = np.zeros(0, np.int64)
            return e, e, np.zeros((0, self.n_values)), ""
        n = self.n
        st = self.stamps[:n] if n == self.stamps.size else self.stamps[:n].copy()
        vals = self.vals[:n] if n == self.vals.shape[0] else self.vals[:n].copy()
        recv = self.recv[:n] if self.keep_recv else self.recv
        # released once read (the arrays are not used again):
        self.stamps = self.vals = self.recv = None  # type: ignore[assignment]
        # check against rosbags' deserializer
        assert self.last is not None  # set by every accepted message, with first
        for k, raw in ((0, self.first), (st.size - 1, bytes(self.last))):
            msg = reader.deserialize(raw, msgtype)
            ref = _values(msg, msgtype)
            if not np.array_equal(ref, vals[k]) or msg.header.frame_id != self.frame or (
                    msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec != st[k]):
                return None
        return st, recv, vals, self.frame


def _count(conns) -> int:
    """Messages the bag's index gives for these connections (0 when unknown)."""
    try:
        return int(sum(int(getattr(c, "msgcount", 0) or 0) for c in conns))
    except (TypeError, ValueError):
        return 0


class _FixedJoints(_Fixed):
    """:class:`_Fixed` for ``sensor_msgs/msg/JointState`` messages of one fixed layout.

    The first message gives the layout: the header, the joint names and the
    position, velocity and effort counts.  Every message must have the same
    size and the same bytes from the ``frame_id`` up to the position array
    (the frame, every name, the position count); the positions are then the
    float64 values at one offset, read for a whole block with numpy.  In
    ROS 2 CDR (little-endian) each sequence count is aligned to 4 bytes and
    the float64 data to 8, counted from the end of the 4-byte encapsulation
    header; ROS 1 has no padding.  ``names`` holds the joint names.
    """

    def __init__(self, is2: bool, capacity: int = 0, keep_recv: bool = True,
                 block: int = _BLOCK) -> None:
        super().__init__(is2, 1, capacity, keep_recv, block)
        self.names: tuple[str, ...] = ()
        self.capacity = max(int(capacity), 16)

    def _layout(self, raw: bytes) -> bool:
        b = self.first = bytes(raw)
        self.size = size = len(b)
        if size < 16 or (self.is2 and b[:2] != b"\x00\x01"):  # little-endian CDR only
            return False

        def u32(at: int) -> int:
            return int.from_bytes(b[at:at + 4], "little")

        def align(at: int, n: int) -> int:
            return at if not self.is2 else 4 + -(-(at - 4) // n) * n

        try:
            n = u32(12)
            frame = b[16:16 + n]
            at = align(16 + n, 4)
            names = []
            count = u32(at)
            at += 4
            if count > size:
                return False
            for _ in range(count):
                at = align(at, 4)
                m = u32(at)
                text = b[at + 4:at + 4 + m]
                names.append((text.rstrip(b"\x00") if self.is2 else text).decode("utf-8"))
                at += 4 + m
            at = align(at, 4)
            npos = u32(at)
            data_at = align(at + 4, 8) if npos else at + 4
        except UnicodeDecodeError:
            return False
        if npos != count or npos == 0 or data_at + 8 * npos > size:
            return False  # (the message by message path names what is wrong)
        self.frame = (frame.rstrip(b"\x00") if self.is2 else frame).decode("utf-8", "replace")
        self.names, self.n_values, self.data_at = tuple(names), npos, data_at
        self.strlen = data_at - 16  # _flush compares bytes 12 .. data_at across messages
        self.vals = np.empty((self.capacity, npos))
        return True

    def finish(self, reader, msgtype: str):
        first, last = self.first, self.last
        got = super().finish(reader, msgtype)
        if got is None or first is None:
            return got
        assert last is not None  # kept with the first message
        for raw in (first, bytes(last)):
            if tuple(reader.deserialize(raw, msgtype).name) != self.names:
                return None
        return got


def _bulk(reader, conns, msgtype: str, n_values: int):
    """Decode one topic's fixed-layout stamped messages (see :class:`_Fixed`), or ``None``."""
    acc = _Fixed(reader.is2, n_values, _count(conns))
    for _c, ts, raw in reader.messages(connections=conns):
        if not acc.add(ts, raw):
            return None
    return acc.finish(reader, msgtype)


def read_pose_and_wrench(reader, path, pose_topic: str, wrench_topic: str,
                         frames: tuple[str, str] | None = None, stamp: str = "header"):
    """Both streams in one pass over the bag when both are fixed-layout stamped messages.

    Parameters
    ----------
    reader : rosbags.highlevel.AnyReader
    path : str or path-like
    pose_topic, wrench_topic : str
    frames : (str, str), optional
    stamp : {"header", "bag"}

    Returns
    -------
    pose : tuple
        As :func:`read_pose_stream`.
    wrench : tuple
        As :func:`read_wrench_stream`.
    """
    pc, ptype = _topic(reader, pose_topic, path, POSE_TYPES, "a pose")
    wc, wtype = _topic(reader, wrench_topic, path, WRENCH_TYPES, "a wrench")
    if ptype == "geometry_msgs/msg/PoseStamped" and pose_topic != wrench_topic:
        keep = stamp == "bag"
        got = _one_pass(reader, {pose_topic: (_Fixed(reader.is2, 7, _count(pc), keep), pc, ptype),
                                 wrench_topic: (_Fixed(reader.is2, 6, _count(wc), keep), wc,
                                                wtype)})
        if got is not None:
            return (_pose_result(got[pose_topic], path, pose_topic, frames, stamp),
                    _wrench_result(got[wrench_topic], path, wrench_topic, stamp))
    return (read_pose_stream(reader, path, pose_topic, frames, stamp),
            read_wrench_stream(reader, path, wrench_topic, stamp))


def _one_pass(reader, streams: dict) -> dict | None:
    """Decode fixed-layout topics in one pass over the bag.

    ``streams`` maps each topic to ``(accumulator, connections, msgtype)``
    (:class:`_Fixed` or :class:`_FixedJoints`).  Returns each topic's finished
    arrays, or ``None`` once any topic's layout is not fixed (the caller then
    reads message by message).
    """
    accs = {topic: acc for topic, (acc, _c, _t) in streams.items()}
    conns = [c for _a, cs, _t in streams.values() for c in cs]
    for c, ts, raw in reader.messages(connections=conns):
        if not accs[c.topic].add(ts, raw):
            return None
    got = {topic: acc.finish(reader, mtype) for topic, (acc, _c, mtype) in streams.items()}
    return None if any(v is None for v in got.values()) else got


def _values(msg, msgtype: str) -> np.ndarray:
    if msgtype == "geometry_msgs/msg/PoseStamped":
        p, o = msg.pose.position, msg.pose.orientation
        return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
    if msgtype == "geometry_msgs/msg/WrenchStamped":
        f, m = msg.wrench.force, msg.wrench.torque
        return np.array([f.x, f.y, f.z, m.x, m.y, m.z])
    if msgtype == "geometry_msgs/msg/TransformStamped":
        p, o = msg.transform.translation, msg.transform.rotation
        return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
    if msgtype == "sensor_msgs/msg/JointState":
        return np.asarray(msg.position, dtype=float)
    raise AssertionError(msgtype)


def _slow(reader, conns, msgtype: str, frame_check: bool = True):
    stamps, recv, vals, frames = [], [], [], set()
    for _c, ts, raw in reader.messages(connections=conns):
        msg = reader.deserialize(raw, msgtype)
        recv.append(ts)
        stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        vals.append(_values(msg, msgtype))
        frames.add(msg.header.frame_id)
    return (np.asarray(stamps, np.int64), np.asarray(recv, np.int64),
            np.asarray(vals, float).reshape(-1, 7 if "Wrench" not in msgtype else 6), frames)


def _pick(stamp_ns: np.ndarray, recv_ns: np.ndarray, stamp: str, topic: str, path) -> np.ndarray:
    if stamp == "bag":
        return recv_ns
    if stamp != "header":
        raise InputError(f"--stamp: expected header or bag, got {stamp!r}")
    if stamp_ns.size and np.all(stamp_ns == 0):
        raise InputError(f"{path}: topic {topic!r}: every header stamp is zero; use --stamp bag "
                         f"(the bag's receive time)")
    return stamp_ns


def read_wrench_stream(reader, path, topic: str, stamp: str = "header"):
    """A WrenchStamped topic: ``(stamps_ns (n,), force (n, 3) N, torque (n, 3) N m, frame_id)``.

    Parameters
    ----------
    reader : rosbags.highlevel.AnyReader
        From :func:`open_bag`.
    path : str or path-like
        The bag, for messages.
    topic : str
    stamp : {"header", "bag"}
        Which time to use.
    """
    conns, msgtype = _topic(reader, topic, path, WRENCH_TYPES, "a wrench")
    got = _bulk(reader, conns, msgtype, 6)
    if got is None:
        st, rv, vals, frames = _slow(reader, conns, msgtype)
        if len(frames) > 1:
            raise InputError(f"{path}: topic {topic!r}: the wrench's frame_id changes "
                             f"({', '.join(sorted(frames))}); expected one sensor frame")
        got = st, rv, vals, next(iter(frames), "")
    return _wrench_result(got, path, topic, stamp)


def _wrench_result(got, path, topic: str, stamp: str):
    st, rv, vals, frame = got
    if st.size < 2:
        raise InputError(f"{path}: topic {topic!r} holds {st.size} message(s); expected a "
                         f"wrench stream")
    return _pick(st, rv, stamp, topic, path), vals[:, :3], vals[:, 3:], frame


def _tf_edges(reader, path, topics: list[str], stamp: str):
    """Every transform on TF topics: {(parent, child): (stamps_ns, pos (n,3), quat (n,4))}."""
    edges: dict[tuple[str, str], list] = {}
    for topic in topics:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            continue
        msgtype = conns[0].msgtype
        static = topic.endswith("tf_static")
        for _c, ts, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, msgtype)
            tfs = msg.transforms if hasattr(msg, "transforms") else [msg]
            for x in tfs:
                st = x.header.stamp.sec * 1_000_000_000 + x.header.stamp.nanosec
                key = (x.header.frame_id.lstrip("/"), x.child_frame_id.lstrip("/"))
                tr, ro = x.transform.translation, x.transform.rotation
                edges.setdefault(key, []).append(
                    (ts if stamp == "bag" else st, static, tr.x, tr.y, tr.z, ro.x, ro.y, ro.z,
                     ro.w))
    out = {}
    for key, rows in edges.items():
        a = np.asarray([r[2:] for r in rows], float)
        st = np.asarray([r[0] for r in rows], np.int64)
        static = all(r[1] for r in rows)
        order = np.argsort(st, kind="stable")
        out[key] = (st[order], a[order, :3], a[order, 3:], static)
    return out


def _chain(edges, parent: str, child: str, path, topics):
    """Edges (key, inverted) from ``parent`` to ``child`` through the TF tree."""
    nbr: dict[str, list] = {}
    for (a, b) in edges:
        nbr.setdefault(a, []).append(((a, b), False, b))
        nbr.setdefault(b, []).append(((a, b), True, a))
    frames = sorted(nbr)
    for f in (parent, child):
        if f not in nbr:
            raise InputError(f"{path}: frame {f!r} does not exist in {', '.join(topics)} (frames:"
                             f" {', '.join(frames) or 'none'})")
    prev: dict[str, tuple] = {parent: ()}
    queue = [parent]
    while queue:
        f = queue.pop(0)
        for key, inv, g in nbr[f]:
            if g not in prev:
                prev[g] = (f, key, inv)
                queue.append(g)
    if child not in prev:
        raise InputError(f"{path}: frames {parent!r} and {child!r} are not connected in "
                         f"{', '.join(topics)}")
    out = []
    f = child
    while f != parent:
        g, key, inv = prev[f]
        out.append((key, inv))
        f = g
    return out[::-1]


def _pose_result(got, path, topic: str, frames, stamp: str):
    st, rv, vals, frame = got
    if frames is not None and frames[0] and frames[0] != frame:
        raise InputError(f"{path}: topic {topic!r} gives the pose in frame {frame!r}, not "
                         f"in {frames[0]!r} (--frames); frame {frames[0]!r} does not exist "
                         f"on that topic")
    if st.size < 2:
        raise InputError(f"{path}: topic {topic!r} holds {st.size} message(s); expected a "
                         f"pose stream")
    return (_pick(st, rv, stamp, topic, path), vals[:, :3],
            quat_normalize(vals[:, 3:], f"{path}: topic {topic!r}"), frame)


def read_pose_stream(reader, path, topic: str, frames: tuple[str, str] | None = None,
                     stamp: str = "header"):
    """The end-effector pose: ``(stamps_ns (n,), position (n, 3) m, quaternion (n, 4), frame)``.

    Parameters
    ----------
    reader : rosbags.highlevel.AnyReader
    path : str or path-like
        The bag, for messages.
    topic : str
        A PoseStamped, TransformStamped or TFMessage topic.
    frames : (str, str), optional
        ``(base, tool)``: required for TF topics (the transform of ``tool`` in
        ``base``, chained through the tree and ``/tf_static``); for a
        PoseStamped topic, ``base`` must be its ``frame_id``.
    stamp : {"header", "bag"}

    Returns
    -------
    stamps_ns, position, quaternion, frame_id
        ``frame_id`` is the base frame the pose is given in.
    """
    conns, msgtype = _topic(reader, topic, path, POSE_TYPES, "a pose")
    if msgtype == "geometry_msgs/msg/PoseStamped":
        got = _bulk(reader, conns, msgtype, 7)
        if got is None:
            st, rv, vals, fr = _slow(reader, conns, msgtype)
            if len(fr) > 1:
                raise InputError(f"{path}: topic {topic!r}: the pose's frame_id changes "
                                 f"({', '.join(sorted(fr))}); expected one base frame")
            got = st, rv, vals, next(iter(fr), "")
        return _pose_result(got, path, topic, frames, stamp)
    if frames is None or not frames[0] or not frames[1]:
        raise InputError(f"{path}: topic {topic!r} holds {msgtype}: name the frame pair with "
                         f"--frames BASE:TOOL ('impedance-pbd topics {path}' lists them)")
    topics = [topic] + [t for t in ("/tf_static", "tf_static")
                        if t != topic and any(c.topic == t for c in reader.connections)]
    edges = _tf_edges(reader, path, topics, stamp)
    chain = _chain(edges, frames[0], frames[1], path, topics)
    dynamic = [edges[k] for k, _inv in chain if not edges[k][3]]
    if not dynamic:
        raise InputError(f"{path}: the transform {frames[0]}->{frames[1]} is static in "
                         f"{', '.join(topics)}; expected a moving end-effector")
    times = max(dynamic, key=lambda e: e[0].size)[0]
    times = np.unique(times)
    if times.size < 2:
        raise InputError(f"{path}: the transform {frames[0]}->{frames[1]} has {times.size} "
                         f"stamp(s); expected a pose stream")
    tq = (times - times[0]) * 1e-9
    pos = np.zeros((times.size, 3))
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (times.size, 1))
    for key, inv in chain:
        st, p, q, static = edges[key]
        ts = (st - times[0]) * 1e-9
        if static or st.size == 1:
            pe = np.repeat(p[-1:], times.size, 0)
            qe = np.repeat(quat_normalize(q[-1:]), times.size, 0)
        else:
            _, first = np.unique(ts, return_index=True)
            ts, p, q = ts[first], p[first], q[first]
            pe = np.column_stack([np.interp(tq, ts, p[:, j]) for j in range(3)])
            qe = slerp(tq, ts, q)
        if inv:
            qe = qe * np.array([-1.0, -1.0, -1.0, 1.0])
            pe = -np.einsum("nij,nj->ni", quat_to_matrix(qe), pe)
        # compose: T = T * T_edge
        pos = pos + np.einsum("nij,nj->ni", quat_to_matrix(quat), pe)
        quat = quat_normalize(quat_multiply(quat, qe))
    quat[quat[:, 3] < 0] *= -1.0
    return times, pos, quat, frames[0]


def read_joint_stream(reader, path, topic: str, joint_names: tuple[str, ...],
                      stamp: str = "header"):
    """A JointState topic: ``(stamps_ns (n,), q (n, len(joint_names)), frame_id)``.

    The positions of ``joint_names`` are picked from each message by name (any
    order, other joints ignored).  Messages that hold none of them (another
    publisher on the topic, e.g. a gripper's) are skipped.

    Parameters
    ----------
    reader : rosbags.highlevel.AnyReader
    path : str or path-like
        The bag, for messages.
    topic : str
        A ``sensor_msgs/msg/JointState`` topic.
    joint_names : tuple of str
        The arm's joints, in the order of its ``q``.
    stamp : {"header", "bag"}

    Returns
    -------
    stamps_ns : array of int64, shape (n,)
    q : array, shape (n, dof)
        rad (m for prismatic joints).
    frame_id : str
        The messages' ``header.frame_id`` (often empty).

    Raises
    ------
    InputError
        A missing topic or another type; a joint of the arm in no message, or
        in some messages only (naming it and the joints there are); a message
        without positions; fewer than 2 messages.
    """
    conns, msgtype = _topic(reader, topic, path, JOINT_TYPES, "joint positions")
    want = tuple(joint_names)
    acc = _FixedJoints(reader.is2, _count(conns), stamp == "bag")
    for _c, ts, raw in reader.messages(connections=conns):
        if not acc.add(ts, raw):
            break
    got = acc.finish(reader, msgtype) if acc.ok else None
    if got is not None:  # one layout: every message has the same joints
        return _joint_result(got, acc.names, path, topic, want, stamp)
    return _joint_slow(reader, conns, msgtype, path, topic, want, stamp)


def _joint_result(got, names: tuple[str, ...], path, topic: str, want: tuple[str, ...],
                  stamp: str):
    """The bulk-decoded JointState of one layout: the arm's joints picked by name."""
    st, rv, vals, frame = got
    if not any(j in names for j in want):
        raise InputError(f"{path}: topic {topic!r} has no joint {want[0]!r} of the arm (its "
                         f"joints: {', '.join(sorted(names)) or 'none'}); expected "
                         f"{', '.join(want)}")
    if st.size and not all(j in names for j in want):
        miss = next(j for j in want if j not in names)
        raise InputError(f"{path}: topic {topic!r}: message 0 has no joint {miss!r} "
                         f"of the arm (it has {', '.join(names) or 'no names'})")
    if st.size < 2:
        raise InputError(f"{path}: topic {topic!r} holds {st.size} message(s) with the "
                         f"arm's joints; expected a joint stream")
    q = vals[:, [names.index(j) for j in want]]
    return _pick(st, rv, stamp, topic, path), q, frame


def read_joints_and_wrench(reader, path, joint_topic: str, joint_names: tuple[str, ...],
                           wrench_topic: str, stamp: str = "header"):
    """Both streams in one pass over the bag when both have one fixed layout.

    Parameters
    ----------
    reader : rosbags.highlevel.AnyReader
    path : str or path-like
    joint_topic : str
        A ``sensor_msgs/msg/JointState`` topic.
    joint_names : tuple of str
        The arm's joints, in the order of its ``q``.
    wrench_topic : str
    stamp : {"header", "bag"}

    Returns
    -------
    joints : tuple
        As :func:`read_joint_stream`.
    wrench : tuple
        As :func:`read_wrench_stream`.
    """
    jc, jtype = _topic(reader, joint_topic, path, JOINT_TYPES, "joint positions")
    wc, wtype = _topic(reader, wrench_topic, path, WRENCH_TYPES, "a wrench")
    if joint_topic != wrench_topic:
        keep = stamp == "bag"
        joints = _FixedJoints(reader.is2, _count(jc), keep)
        got = _one_pass(reader, {joint_topic: (joints, jc, jtype),
                                 wrench_topic: (_Fixed(reader.is2, 6, _count(wc), keep), wc,
                                                wtype)})
        if got is not None:
            return (_joint_result(got[joint_topic], joints.names, path, joint_topic,
                                  tuple(joint_names), stamp),
                    _wrench_result(got[wrench_topic], path, wrench_topic, stamp))
    return (read_joint_stream(reader, path, joint_topic, joint_names, stamp),
            read_wrench_stream(reader, path, wrench_topic, stamp))


def _joint_slow(reader, conns, msgtype: str, path, topic: str, want: tuple[str, ...],
                stamp: str):
    """JointState message by message (rosbags' deserializer): any mix of layouts."""
    index: dict[tuple[str, ...], np.ndarray | None] = {}
    stamps, recv, rows, frames = [], [], [], set()
    seen: set[str] = set()
    for k, (_c, ts, raw) in enumerate(reader.messages(connections=conns)):
        msg = reader.deserialize(raw, msgtype)
        names = tuple(msg.name)
        if names not in index:
            seen.update(names)
            have = [j for j in want if j in names]
            if not have:
                index[names] = None
            elif len(have) < len(want):
                miss = next(j for j in want if j not in names)
                raise InputError(f"{path}: topic {topic!r}: message {k} has no joint {miss!r} "
                                 f"of the arm (it has {', '.join(names) or 'no names'})")
            else:
                index[names] = np.array([names.index(j) for j in want])
        idx = index[names]
        if idx is None:
            continue
        pos = np.asarray(msg.position, dtype=float)
        if pos.size != len(names):
            raise InputError(f"{path}: topic {topic!r}: message {k} has {len(names)} joint names "
                             f"and {pos.size} positions; expected one position per joint")
        rows.append(pos[idx])
        recv.append(ts)
        stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        frames.add(msg.header.frame_id)
    if not rows:
        miss = next((j for j in want if j not in seen), want[0])
        raise InputError(f"{path}: topic {topic!r} has no joint {miss!r} of the arm (its joints:"
                         f" {', '.join(sorted(seen)) or 'none'}); expected "
                         f"{', '.join(want)}")
    if len(rows) < 2:
        raise InputError(f"{path}: topic {topic!r} holds {len(rows)} message(s) with the arm's "
                         f"joints; expected a joint stream")
    st = _pick(np.asarray(stamps, np.int64), np.asarray(recv, np.int64), stamp, topic, path)
    return st, np.asarray(rows, float).reshape(-1, len(want)), next(iter(sorted(frames)), "")
