"""The replay plan: what a Cartesian impedance controller needs to replay a task.

A plan is a time series of the Cartesian setpoint ``x_ref`` (m) and its
velocity (m/s), the 3x3 stiffness ``K_x`` (N/m) and damping ``D_x`` (N s/m)
scheduled by the demonstration's phase, and the phase itself (0 = free motion,
1 = constrained motion), together with the two gain sets and the force
hysteresis a controller with contact-transition control switches with
(thesis section 4.3).

File formats
------------
``plan.csv``
    header line, then one row per sample, columns::

        t, x, y, z, vx, vy, vz, phase,
        Kxx, Kxy, Kxz, Kyx, Kyy, Kyz, Kzx, Kzy, Kzz,
        Dxx, Dxy, Dxz, Dyx, Dyy, Dyz, Dzx, Dzy, Dzz

    (s, m, m/s, -, N/m, N s/m; matrices row-major).  Floats are written in
    their shortest round-trip form (the logs' dialect), so a plan round-trips bit for bit.
    When the demonstration had an orientation, four more columns
    ``qx, qy, qz, qw`` follow (the demonstrated tool orientation).
``plan.json``
    the same series as arrays plus the metadata: ``sample_time``, ``robot``
    (the arm the plan was designed for, or ``null``), ``frame_id`` (the frame
    of positions and gains), ``controlled_axes``, ``free_gains`` and
    ``constrained_gains`` (stiffness, damping 3x3, inertia scaling per joint
    of that arm or ``null``), ``hysteresis`` (``f_high``, ``f_low``, N),
    ``normal`` and ``surface_point`` of each contact segment, and ``phases``:
    per phase its span and the stiffness in its principal frame (the frame as
    a quaternion, the translational stiffness and damping along its axes,
    the rotational stiffness and damping when given), what a Cartesian
    impedance controller with per-axis gains of a target frame takes.
``plan_gains.yaml``
    the per-phase gains alone (:meth:`ReplayPlan.gains_yaml`).
``plan_mcap/`` (ROS 2 bag, MCAP storage; needs ``rosbags``)
    the plan as messages stamped on its clock (:meth:`ReplayPlan.write_mcap`):
    ``/impedance_pbd/plan/equilibrium_pose`` (geometry_msgs/msg/PoseStamped),
    ``/impedance_pbd/plan/equilibrium_twist`` (geometry_msgs/msg/TwistStamped),
    ``/impedance_pbd/plan/stiffness`` and ``/impedance_pbd/plan/damping``
    (std_msgs/msg/Float64MultiArray, 3x3 row-major, N/m and N s/m),
    ``/impedance_pbd/plan/phase`` (std_msgs/msg/UInt8), ``/impedance_pbd/plan/time``
    (std_msgs/msg/Float64, the plan's time in s exactly; stamps are it rounded
    to ns) and ``/impedance_pbd/plan/metadata`` (std_msgs/msg/String, once:
    the JSON metadata of ``plan.json``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd._io import atomic_write_text, to_jsonable
from impedance_pbd.errors import InputError
from impedance_pbd.logs._log import ORIENTATION_COLUMNS
from impedance_pbd.logs._results import exact_csv_text

__all__ = ["GainSet", "ReplayPlan", "read_plan_csv", "read_plan_json", "read_plan_mcap",
           "for_robot", "PLAN_TOPICS", "principal_frame"]

_MAT = [a + b for a in AXIS_NAMES for b in AXIS_NAMES]
PLAN_COLUMNS = (
    ["t", "x", "y", "z", "vx", "vy", "vz", "phase"]
    + [f"K{m}" for m in _MAT]
    + [f"D{m}" for m in _MAT]
)


@dataclass(frozen=True)
class GainSet:
    """One set of Cartesian impedance gains.

    Attributes
    ----------
    stiffness : array, shape (3, 3)
        K_x, N/m (symmetric positive semidefinite).
    damping : array, shape (3, 3)
        D_x, N s/m.
    inertia_scaling : array, shape (n_joints,) or None
        B_theta per joint of the arm the plan is for, kg m^2 (``None``: an
        arm the project does not model).
    """

    stiffness: np.ndarray
    damping: np.ndarray
    inertia_scaling: np.ndarray | None

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping"):
            m = np.asarray(getattr(self, name), dtype=float)
            if m.shape != (3, 3) or not np.all(np.isfinite(m)):
                raise InputError(f"gain {name} must be a finite 3x3 matrix, got shape {m.shape}")
            if np.min(np.linalg.eigvalsh(0.5 * (m + m.T))) < -1e-9 * max(1.0, np.abs(m).max()):
                raise InputError(f"gain {name} must be positive semidefinite")
            object.__setattr__(self, name, m)
        if self.inertia_scaling is None:
            return
        b = np.asarray(self.inertia_scaling, dtype=float).reshape(-1)
        if b.size < 1 or np.any(~(b > 0)):
            raise InputError(f"inertia_scaling must be positive values, one per joint, got "
                             f"{b.tolist()}")
        object.__setattr__(self, "inertia_scaling", b)

    @classmethod
    def diagonal(cls, k: tuple[float, float, float], d: tuple[float, float, float],
                 inertia_scaling: tuple[float, float]) -> GainSet:
        """Diagonal gains from per-axis stiffness (N/m) and damping (N s/m)."""
        return cls(np.diag(np.asarray(k, float)), np.diag(np.asarray(d, float)),
                   np.asarray(inertia_scaling, float))

    def to_dict(self) -> dict[str, Any]:
        return {"stiffness": self.stiffness, "damping": self.damping,
                "inertia_scaling": self.inertia_scaling}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GainSet:
        try:
            b = d.get("inertia_scaling")
            return cls(np.asarray(d["stiffness"], float), np.asarray(d["damping"], float),
                       None if b is None else np.asarray(b, float))
        except KeyError as exc:
            raise InputError(f"gain set lacks field {exc.args[0]!r}") from None


@dataclass(frozen=True)
class ReplayPlan:
    """A replay plan (see the module docstring for the layout).

    Attributes
    ----------
    t : array, shape (n,)
        Time, s, uniformly sampled.
    setpoint : array, shape (n, 3)
        x_ref, m.
    setpoint_velocity : array, shape (n, 3)
        dx_ref/dt, m/s.
    phase : array, shape (n,), int
        0 free, 1 constrained (from the identification's segments).
    stiffness : array, shape (n, 3, 3)
        K_x scheduled by phase, N/m.
    damping : array, shape (n, 3, 3)
        D_x scheduled by phase, N s/m.
    free_gains, constrained_gains : GainSet
        The two gain sets of contact-transition control; ``constrained_gains``
        holds the damping and inertia scaling, its stiffness the design of the
        first contact segment.
    f_high, f_low : float
        Force hysteresis thresholds, N.
    robot : str or None
        Name of the arm the plan was designed for (``None``: none named).
    controlled_axes : tuple of int
        Base-frame axes the controller acts on (e.g. (0, 2) for x, z).
    contacts : list of dict
        Per contact segment: ``start``, ``end`` (s), ``normal`` (3,),
        ``surface_point`` (3,).
    frame_id : str
        Frame of the setpoints, stiffness and damping (the log's base frame).
    orientation : array, shape (n, 4) or None
        Demonstrated tool orientation ``qx, qy, qz, qw`` per sample.
    rotational_stiffness, rotational_damping : float or None
        N m/rad and N m s/rad about every axis, for controllers that also
        hold the orientation (options; not identified).
    """

    t: np.ndarray
    setpoint: np.ndarray
    setpoint_velocity: np.ndarray
    phase: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    free_gains: GainSet
    constrained_gains: GainSet
    f_high: float = D.HYSTERESIS_HIGH
    f_low: float = D.HYSTERESIS_LOW
    robot: str | None = None
    controlled_axes: tuple[int, ...] = D.CONTROLLED_AXES
    contacts: list[dict[str, Any]] = field(default_factory=list)
    frame_id: str = "base"
    orientation: np.ndarray | None = None
    rotational_stiffness: float | None = None
    rotational_damping: float | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        shapes = {"setpoint": (n, 3), "setpoint_velocity": (n, 3), "phase": (n,),
                  "stiffness": (n, 3, 3), "damping": (n, 3, 3)}
        for name, shp in shapes.items():
            a = np.asarray(getattr(self, name))
            if a.shape != shp:
                raise InputError(f"plan field {name} has shape {a.shape}, expected {shp}")
            if not np.all(np.isfinite(a)):
                raise InputError(f"plan field {name} contains NaN or Inf")
        if n < 2 or np.any(np.diff(self.t) <= 0):
            raise InputError("plan time must have >= 2 strictly increasing samples")
        if self.f_low > self.f_high:
            raise InputError(f"hysteresis f_low={self.f_low} N exceeds f_high={self.f_high} N")
        if self.orientation is not None:
            q = np.asarray(self.orientation, dtype=float)
            if q.shape != (n, 4) or not np.all(np.isfinite(q)):
                raise InputError(f"plan field orientation has shape {q.shape}, expected {(n, 4)}")
            if np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) > 1e-6:
                raise InputError("plan field orientation must hold unit quaternions")
            object.__setattr__(self, "orientation", q)
        for name in ("rotational_stiffness", "rotational_damping"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v >= 0):
                raise InputError(f"plan {name} must be >= 0, got {v!r}")

    @property
    def sample_time(self) -> float:
        """Sampling period of the plan, s."""
        return float(self.t[1] - self.t[0])

    # -- CSV ---------------------------------------------------------------
    def _repr_html_(self) -> str:
        from impedance_pbd._html import html_summary

        facts = [("robot", str(self.robot)),
                 ("samples", f"{self.t.size} at {1.0 / self.sample_time:.4g} Hz, "
                             f"{self.t[-1] - self.t[0]:.3f} s"),
                 ("hysteresis", f"{self.f_high:g} / {self.f_low:g} N")]
        rows = [(f"{c['start']:.3f}-{c['end']:.3f} s",
                 "[" + ", ".join(f"{float(v) + 0.0:.3f}" for v in c["normal"]) + "]")
                for c in self.contacts]
        return html_summary("Replay plan", facts, ("constrained phase", "normal"), rows)

    def to_csv_text(self) -> str:
        """The plan as CSV text (columns ``PLAN_COLUMNS``, then ``qx..qw`` with an orientation)."""
        n = len(self.t)
        cols = [self.t, self.setpoint, self.setpoint_velocity, self.phase.astype(float),
                self.stiffness.reshape(n, 9), self.damping.reshape(n, 9)]
        names = list(PLAN_COLUMNS)
        if self.orientation is not None:
            cols.append(self.orientation)
            names += list(ORIENTATION_COLUMNS)
        return exact_csv_text(names, np.column_stack(cols))

    def metadata(self) -> dict[str, Any]:
        return {
            "format": "impedance-pbd replay plan",
            "version": 2,
            "sample_time": self.sample_time,
            "robot": self.robot,
            "frame_id": self.frame_id,
            "controlled_axes": list(self.controlled_axes),
            "free_gains": self.free_gains.to_dict(),
            "constrained_gains": self.constrained_gains.to_dict(),
            "hysteresis": {"f_high": self.f_high, "f_low": self.f_low},
            "contacts": self.contacts,
            "columns": PLAN_COLUMNS + (list(ORIENTATION_COLUMNS)
                                       if self.orientation is not None else []),
            "rotational_stiffness": self.rotational_stiffness,
            "rotational_damping": self.rotational_damping,
            "phases": self.phases(),
        }

    def phases(self) -> list[dict[str, Any]]:
        """Per phase (maximal run of equal phase and gains) its gains in their principal frame.

        Returns
        -------
        list of dict
            ``index``, ``kind`` (``free``/``constrained``), ``start``, ``end``
            (s), ``start_index``, ``end_index`` (inclusive), ``frame_quaternion``
            (``qx, qy, qz, qw`` of the principal frame in ``frame_id``; for a
            constrained phase its z axis is the contact's outward normal),
            ``translational_stiffness`` and ``translational_damping`` (N/m,
            N s/m along the frame's axes: ``K = R diag(k) R^T``),
            ``damping_off_diagonal`` (largest off-diagonal of ``R^T D R``,
            N s/m: 0 when the damping shares the frame), ``rotational_stiffness``
            and ``rotational_damping`` (or ``None``).
        """
        n = len(self.t)
        flat = np.column_stack([self.phase, self.stiffness.reshape(n, 9),
                                self.damping.reshape(n, 9)])
        change = np.nonzero(np.any(flat[1:] != flat[:-1], axis=1))[0] + 1
        starts = np.concatenate([[0], change])
        ends = np.concatenate([change - 1, [n - 1]])
        out = []
        for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
            K, D = self.stiffness[a], self.damping[a]
            normal = None
            if self.phase[a] == 1:
                mid = 0.5 * (self.t[a] + self.t[b])
                for c in self.contacts:
                    if c["start"] - self.sample_time <= mid <= c["end"] + self.sample_time:
                        normal = np.asarray(c["normal"], dtype=float)
                        break
            q, kd, R = principal_frame(K, normal)
            Dp = R.T @ D @ R
            off = float(np.max(np.abs(Dp - np.diag(np.diag(Dp)))))
            out.append({"index": k, "kind": "constrained" if self.phase[a] == 1 else "free",
                        "start": float(self.t[a]), "end": float(self.t[b]),
                        "start_index": int(a), "end_index": int(b),
                        "frame_quaternion": q, "translational_stiffness": kd,
                        "translational_damping": np.diag(Dp).copy(),
                        "damping_off_diagonal": off,
                        "rotational_stiffness": self.rotational_stiffness,
                        "rotational_damping": self.rotational_damping})
        return out

    def gains_yaml(self) -> str:
        """The per-phase gains (:meth:`phases`) as YAML, for controllers configured per phase."""
        def num(v) -> str:
            return "null" if v is None else repr(float(v))

        def vec(v) -> str:
            return "[" + ", ".join(num(x) for x in v) + "]"

        lines = ["# impedance-pbd per-phase Cartesian impedance gains (plan.json 'phases')",
                 "# stiffness N/m and damping N s/m along the axes of the phase's frame,",
                 "# given as a quaternion qx, qy, qz, qw in frame_id",
                 f"frame_id: {json.dumps(self.frame_id)}",
                 f"robot: {json.dumps(self.robot)}",
                 f"hysteresis: {{f_high: {num(self.f_high)}, f_low: {num(self.f_low)}}}",
                 "phases:"]
        for ph in self.phases():
            lines += [f"  - index: {ph['index']}",
                      f"    kind: {ph['kind']}",
                      f"    start: {num(ph['start'])}",
                      f"    end: {num(ph['end'])}",
                      f"    frame_quaternion: {vec(ph['frame_quaternion'])}",
                      f"    translational_stiffness: {vec(ph['translational_stiffness'])}",
                      f"    translational_damping: {vec(ph['translational_damping'])}",
                      f"    rotational_stiffness: {num(ph['rotational_stiffness'])}",
                      f"    rotational_damping: {num(ph['rotational_damping'])}"]
        return "\n".join(lines) + "\n"

    def write_mcap(self, path: str | os.PathLike) -> Path:
        """Write the plan as a ROS 2 bag with MCAP storage (topics in the module docstring).

        Parameters
        ----------
        path : str or path-like
            A new directory (rosbags writes ``metadata.yaml`` and the ``.mcap`` file in it).

        Returns
        -------
        Path
        """
        try:
            from rosbags.rosbag2 import StoragePlugin, Writer
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise InputError("the MCAP export needs 'rosbags': pip install "
                             "'impedance-pbd[robot]'") from None
        ts = get_typestore(Stores.ROS2_HUMBLE)
        T = ts.types
        Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
        Vec, Point, Quat = (T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Point"],
                            T["geometry_msgs/msg/Quaternion"])
        Arr, Layout, Dim = (T["std_msgs/msg/Float64MultiArray"],
                            T["std_msgs/msg/MultiArrayLayout"],
                            T["std_msgs/msg/MultiArrayDimension"])
        layout = Layout(dim=[Dim(label="rows", size=3, stride=9),
                             Dim(label="cols", size=3, stride=3)], data_offset=0)
        q = (self.orientation if self.orientation is not None
             else np.tile([0.0, 0.0, 0.0, 1.0], (len(self.t), 1)))
        stamps = np.round(self.t * 1e9).astype(np.int64)
        if stamps[0] < 0:
            raise InputError("the MCAP export needs plan times >= 0")
        path = Path(path)
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {name: w.add_connection(topic, typ, typestore=ts)
                     for name, (topic, typ) in PLAN_TOPICS.items()}

            def put(name: str, ns: int, msg) -> None:
                w.write(conns[name], int(ns), ts.serialize_cdr(msg, PLAN_TOPICS[name][1]))

            meta = {k: v for k, v in self.metadata().items()}
            put("metadata", stamps[0], T["std_msgs/msg/String"](
                data=json.dumps(to_jsonable(meta), sort_keys=True)))
            for i, ns in enumerate(stamps):
                h = Header(stamp=Time(sec=int(ns // 1_000_000_000),
                                      nanosec=int(ns % 1_000_000_000)), frame_id=self.frame_id)
                p, v = self.setpoint[i], self.setpoint_velocity[i]
                put("pose", ns, T["geometry_msgs/msg/PoseStamped"](
                    header=h, pose=T["geometry_msgs/msg/Pose"](
                        position=Point(x=p[0], y=p[1], z=p[2]),
                        orientation=Quat(x=q[i, 0], y=q[i, 1], z=q[i, 2], w=q[i, 3]))))
                put("twist", ns, T["geometry_msgs/msg/TwistStamped"](
                    header=h, twist=T["geometry_msgs/msg/Twist"](
                        linear=Vec(x=v[0], y=v[1], z=v[2]), angular=Vec(x=0.0, y=0.0, z=0.0))))
                put("stiffness", ns, Arr(layout=layout,
                                         data=np.ascontiguousarray(self.stiffness[i]).ravel()))
                put("damping", ns, Arr(layout=layout,
                                       data=np.ascontiguousarray(self.damping[i]).ravel()))
                put("phase", ns, T["std_msgs/msg/UInt8"](data=int(self.phase[i])))
                put("time", ns, T["std_msgs/msg/Float64"](data=float(self.t[i])))
        return path

    def to_json_text(self) -> str:
        """The plan (series and metadata) as JSON text; floats keep full precision."""
        d = self.metadata()
        d["series"] = {
            "t": self.t, "setpoint": self.setpoint, "setpoint_velocity": self.setpoint_velocity,
            "phase": self.phase.astype(int), "stiffness": self.stiffness, "damping": self.damping,
        }
        if self.orientation is not None:
            d["series"]["orientation"] = self.orientation
        return json.dumps(to_jsonable(d), sort_keys=True) + "\n"

    def write(self, directory: str | os.PathLike) -> tuple[Path, Path]:
        """Write ``plan.csv`` and ``plan.json`` into ``directory`` (atomically).

        ``plan_gains.yaml`` and the MCAP export are written by
        :meth:`write_robot_formats`.
        """
        directory = Path(directory)
        return (atomic_write_text(directory / "plan.csv", self.to_csv_text()),
                atomic_write_text(directory / "plan.json", self.to_json_text()))

    def write_robot_formats(self, directory: str | os.PathLike, mcap: bool = True
                            ) -> list[Path]:
        """Write ``plan_gains.yaml`` and (with ``mcap``) the ``plan_mcap/`` bag into ``directory``.

        Parameters
        ----------
        directory : str or path-like
        mcap : bool
            Also write the MCAP export (needs ``rosbags``).

        Returns
        -------
        list of Path
        """
        directory = Path(directory)
        out = [atomic_write_text(directory / "plan_gains.yaml", self.gains_yaml())]
        if mcap:
            out.append(self.write_mcap(directory / "plan_mcap"))
        return out

    @classmethod
    def _from_series(cls, meta: dict[str, Any], t, sp, spv, phase, K, D,
                     orientation=None) -> ReplayPlan:
        try:
            return cls(
                t=np.asarray(t, float), setpoint=np.asarray(sp, float),
                setpoint_velocity=np.asarray(spv, float),
                phase=np.asarray(phase).astype(int), stiffness=np.asarray(K, float),
                damping=np.asarray(D, float),
                free_gains=GainSet.from_dict(meta["free_gains"]),
                constrained_gains=GainSet.from_dict(meta["constrained_gains"]),
                f_high=float(meta["hysteresis"]["f_high"]),
                f_low=float(meta["hysteresis"]["f_low"]),
                robot=None if meta["robot"] is None else str(meta["robot"]),
                frame_id=str(meta.get("frame_id", "base")),
                orientation=None if orientation is None else np.asarray(orientation, float),
                rotational_stiffness=meta.get("rotational_stiffness"),
                rotational_damping=meta.get("rotational_damping"),
                controlled_axes=tuple(int(a) for a in meta["controlled_axes"]),
                contacts=[{k: (np.asarray(v, float) if isinstance(v, list) else v)
                           for k, v in c.items()} for c in meta.get("contacts", [])],
            )
        except KeyError as exc:
            raise InputError(f"plan metadata lacks field {exc.args[0]!r}") from None


def for_robot(plan: ReplayPlan, log=None, robot: str | None = "keep", frame_id: str | None = None,
              rotational_stiffness: float | None = None,
              rotational_damping: float | None = None) -> ReplayPlan:
    """The plan for a named arm (or none), in a named frame, with the demonstrated orientation.

    Parameters
    ----------
    plan : ReplayPlan
        As designed (``plan.robot`` is the arm whose inertia scaling it holds).
    log : DemonstrationLog, optional
        Its orientation (``qx..qw``), when it has one, is interpolated (slerp)
        onto the plan's times.
    robot : str or None
        The arm the plan is for; ``"keep"``: unchanged.  Unless it is the
        arm the plan was designed for, ``inertia_scaling`` is omitted
        (``None``): it is sized per joint of that arm only.
    frame_id : str, optional
        Frame of the positions and gains (default: unchanged).
    rotational_stiffness, rotational_damping : float, optional
        N m/rad, N m s/rad.

    Returns
    -------
    ReplayPlan
    """
    import dataclasses

    changes: dict[str, Any] = {}
    if robot != "keep":
        changes["robot"] = robot
        if robot != plan.robot:
            changes["free_gains"] = dataclasses.replace(plan.free_gains, inertia_scaling=None)
            changes["constrained_gains"] = dataclasses.replace(plan.constrained_gains,
                                                               inertia_scaling=None)
    if frame_id:
        changes["frame_id"] = frame_id
    if log is not None and getattr(log, "orientation", None) is not None:
        from impedance_pbd.logs._frames import slerp

        changes["orientation"] = slerp(plan.t, log.t, log.orientation)
    if rotational_stiffness is not None:
        changes["rotational_stiffness"] = float(rotational_stiffness)
    if rotational_damping is not None:
        changes["rotational_damping"] = float(rotational_damping)
    return dataclasses.replace(plan, **changes)


def read_plan_json(path: str | os.PathLike) -> ReplayPlan:
    """Read a plan written by :meth:`ReplayPlan.write` from ``plan.json``.

    Parameters
    ----------
    path : str or path-like
        The ``plan.json`` file.

    Returns
    -------
    ReplayPlan
    """
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot read plan JSON ({exc})") from None
    s = d.get("series")
    if not isinstance(s, dict):
        raise InputError(f"{path}: no 'series' object")
    try:
        return ReplayPlan._from_series(d, s["t"], s["setpoint"], s["setpoint_velocity"],
                                       s["phase"], s["stiffness"], s["damping"],
                                       s.get("orientation"))
    except KeyError as exc:
        raise InputError(f"{path}: series lacks {exc.args[0]!r}") from None


def read_plan_csv(csv_path: str | os.PathLike, json_path: str | os.PathLike) -> ReplayPlan:
    """Read the series from ``plan.csv`` and the metadata from ``plan.json``.

    Parameters
    ----------
    csv_path, json_path : str or path-like
        The two files written by :meth:`ReplayPlan.write`.

    Returns
    -------
    ReplayPlan
    """
    csv_path = Path(csv_path)
    try:
        header = csv_path.open().readline().strip().split(",")
        data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"{csv_path}: cannot read plan CSV ({exc})") from None
    if header not in (PLAN_COLUMNS, PLAN_COLUMNS + list(ORIENTATION_COLUMNS)):
        missing = [c for c in PLAN_COLUMNS if c not in header]
        raise InputError(f"{csv_path}: columns differ from the plan format (missing {missing})")
    meta = json.loads(Path(json_path).read_text())
    n = data.shape[0]
    return ReplayPlan._from_series(meta, data[:, 0], data[:, 1:4], data[:, 4:7], data[:, 7],
                                   data[:, 8:17].reshape(n, 3, 3),
                                   data[:, 17:26].reshape(n, 3, 3),
                                   data[:, 26:30] if len(header) > 26 else None)


#: Topics and message types of the MCAP export (:meth:`ReplayPlan.write_mcap`).
PLAN_TOPICS = {
    "pose": ("/impedance_pbd/plan/equilibrium_pose", "geometry_msgs/msg/PoseStamped"),
    "twist": ("/impedance_pbd/plan/equilibrium_twist", "geometry_msgs/msg/TwistStamped"),
    "stiffness": ("/impedance_pbd/plan/stiffness", "std_msgs/msg/Float64MultiArray"),
    "damping": ("/impedance_pbd/plan/damping", "std_msgs/msg/Float64MultiArray"),
    "phase": ("/impedance_pbd/plan/phase", "std_msgs/msg/UInt8"),
    "time": ("/impedance_pbd/plan/time", "std_msgs/msg/Float64"),
    "metadata": ("/impedance_pbd/plan/metadata", "std_msgs/msg/String"),
}


def read_plan_mcap(path: str | os.PathLike) -> ReplayPlan:
    """Read a plan written by :meth:`ReplayPlan.write_mcap` back (rosbags' reader).

    Parameters
    ----------
    path : str or path-like
        The bag directory.

    Returns
    -------
    ReplayPlan
    """
    from impedance_pbd.logs._ros import open_bag

    rows: dict[str, list] = {k: [] for k in PLAN_TOPICS}
    by_topic = {topic: name for name, (topic, _typ) in PLAN_TOPICS.items()}
    with open_bag(path) as reader:
        conns = [c for c in reader.connections if c.topic in by_topic]
        for c, _ns, raw in reader.messages(connections=conns):
            rows[by_topic[c.topic]].append(reader.deserialize(raw, c.msgtype))
    if len(rows["metadata"]) != 1 or not rows["time"]:
        raise InputError(f"{path}: not an impedance-pbd plan export (no metadata or time topic)")
    meta = json.loads(rows["metadata"][0].data)
    pose = rows["pose"]
    sp = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in pose])
    q = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                   m.pose.orientation.w] for m in pose])
    tw = rows["twist"]
    spv = np.array([[m.twist.linear.x, m.twist.linear.y, m.twist.linear.z] for m in tw])
    K = np.array([np.asarray(m.data, float).reshape(3, 3) for m in rows["stiffness"]])
    D = np.array([np.asarray(m.data, float).reshape(3, 3) for m in rows["damping"]])
    phase = np.array([m.data for m in rows["phase"]])
    t = np.array([m.data for m in rows["time"]])
    has_q = any(c in meta.get("columns", []) for c in ORIENTATION_COLUMNS)
    return ReplayPlan._from_series(meta, t, sp, spv, phase, K, D, q if has_q else None)


def principal_frame(K: np.ndarray, normal: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frame in which a stiffness is diagonal: ``K = R diag(k) R^T``.

    With a contact ``normal`` whose direction is an eigenvector of ``K``, the
    frame's z axis is the normal and x the base x (or y) projected on the
    surface; otherwise the eigenvectors of ``K`` (ascending), right-handed;
    a diagonal ``K`` keeps the base frame.

    Parameters
    ----------
    K : array, shape (3, 3)
        Symmetric stiffness, N/m.
    normal : array, shape (3,), optional
        Outward contact normal.

    Returns
    -------
    quaternion : array, shape (4,)
        ``qx, qy, qz, qw`` of ``R``.
    diagonal : array, shape (3,)
        N/m along the frame's axes.
    R : array, shape (3, 3)
        Columns: the frame's axes in the base frame.
    """
    from impedance_pbd.logs._frames import matrix_to_quat

    K = 0.5 * (np.asarray(K, float) + np.asarray(K, float).T)
    scale = max(1.0, float(np.abs(K).max()))
    R = None
    if normal is not None:
        z = np.asarray(normal, float) / np.linalg.norm(normal)
        ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = ref - (ref @ z) * z
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
    elif np.max(np.abs(K - np.diag(np.diag(K)))) <= 1e-12 * scale:
        R = np.eye(3)
    if R is not None:
        Kp = R.T @ K @ R
        if np.max(np.abs(Kp - np.diag(np.diag(Kp)))) > 1e-9 * scale:
            R = None
    if R is None:
        _, R = np.linalg.eigh(K)
        if np.linalg.det(R) < 0:
            R[:, 0] *= -1.0
    return matrix_to_quat(R), np.diag(R.T @ K @ R).copy(), R
