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

    (s, m, m/s, -, N/m, N s/m; matrices row-major).  Floats are written with
    17 significant digits, so a plan round-trips bit for bit.
``plan.json``
    the same series as arrays plus the metadata: ``sample_time``, ``robot``,
    ``controlled_axes``, ``free_gains`` and ``constrained_gains`` (stiffness,
    damping 3x3, inertia scaling (2,)), ``hysteresis`` (``f_high``,
    ``f_low``, N), ``normal`` and ``surface_point`` of each contact segment.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impedance_pbd._io import atomic_write_text, to_jsonable
from impedance_pbd.errors import InputError

__all__ = ["GainSet", "ReplayPlan", "read_plan_csv", "read_plan_json"]

_MAT = [a + b for a in "xyz" for b in "xyz"]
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
    inertia_scaling : array, shape (2,)
        B_theta per joint, kg m^2.
    """

    stiffness: np.ndarray
    damping: np.ndarray
    inertia_scaling: np.ndarray

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping"):
            m = np.asarray(getattr(self, name), dtype=float)
            if m.shape != (3, 3) or not np.all(np.isfinite(m)):
                raise InputError(f"gain {name} must be a finite 3x3 matrix, got shape {m.shape}")
            if np.min(np.linalg.eigvalsh(0.5 * (m + m.T))) < -1e-9 * max(1.0, np.abs(m).max()):
                raise InputError(f"gain {name} must be positive semidefinite")
            object.__setattr__(self, name, m)
        b = np.asarray(self.inertia_scaling, dtype=float).reshape(-1)
        if b.shape != (2,) or np.any(b <= 0):
            raise InputError(f"inertia_scaling must be 2 positive values, got {b.tolist()}")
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
            return cls(np.asarray(d["stiffness"], float), np.asarray(d["damping"], float),
                       np.asarray(d["inertia_scaling"], float))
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
    robot : str
        Name of the arm the plan was made for.
    controlled_axes : tuple of int
        Base-frame axes the controller acts on (e.g. (0, 2) for x, z).
    contacts : list of dict
        Per contact segment: ``start``, ``end`` (s), ``normal`` (3,),
        ``surface_point`` (3,).
    """

    t: np.ndarray
    setpoint: np.ndarray
    setpoint_velocity: np.ndarray
    phase: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    free_gains: GainSet
    constrained_gains: GainSet
    f_high: float = 2.5
    f_low: float = 0.5
    robot: str = "laboratory"
    controlled_axes: tuple[int, ...] = (0, 2)
    contacts: list[dict[str, Any]] = field(default_factory=list)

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

    @property
    def sample_time(self) -> float:
        """Sampling period of the plan, s."""
        return float(self.t[1] - self.t[0])

    # -- CSV ---------------------------------------------------------------
    def to_csv_text(self) -> str:
        """The plan as CSV text (columns ``PLAN_COLUMNS``)."""
        n = len(self.t)
        data = np.column_stack([
            self.t, self.setpoint, self.setpoint_velocity, self.phase.astype(float),
            self.stiffness.reshape(n, 9), self.damping.reshape(n, 9),
        ])
        buf = io.StringIO()
        buf.write(",".join(PLAN_COLUMNS) + "\n")
        np.savetxt(buf, data, delimiter=",", fmt="%.17g")
        return buf.getvalue()

    def metadata(self) -> dict[str, Any]:
        return {
            "format": "impedance-pbd replay plan",
            "version": 1,
            "sample_time": self.sample_time,
            "robot": self.robot,
            "controlled_axes": list(self.controlled_axes),
            "free_gains": self.free_gains.to_dict(),
            "constrained_gains": self.constrained_gains.to_dict(),
            "hysteresis": {"f_high": self.f_high, "f_low": self.f_low},
            "contacts": self.contacts,
            "columns": PLAN_COLUMNS,
        }

    def to_json_text(self) -> str:
        """The plan (series and metadata) as JSON text; floats keep full precision."""
        d = self.metadata()
        d["series"] = {
            "t": self.t, "setpoint": self.setpoint, "setpoint_velocity": self.setpoint_velocity,
            "phase": self.phase.astype(int), "stiffness": self.stiffness, "damping": self.damping,
        }
        return json.dumps(to_jsonable(d), sort_keys=True) + "\n"

    def write(self, directory: str | os.PathLike) -> tuple[Path, Path]:
        """Write ``plan.csv`` and ``plan.json`` into ``directory`` (atomically)."""
        directory = Path(directory)
        return (atomic_write_text(directory / "plan.csv", self.to_csv_text()),
                atomic_write_text(directory / "plan.json", self.to_json_text()))

    @classmethod
    def _from_series(cls, meta: dict[str, Any], t, sp, spv, phase, K, D) -> ReplayPlan:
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
                robot=str(meta["robot"]),
                controlled_axes=tuple(int(a) for a in meta["controlled_axes"]),
                contacts=[{k: (np.asarray(v, float) if isinstance(v, list) else v)
                           for k, v in c.items()} for c in meta.get("contacts", [])],
            )
        except KeyError as exc:
            raise InputError(f"plan metadata lacks field {exc.args[0]!r}") from None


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
                                       s["phase"], s["stiffness"], s["damping"])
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
    if header != PLAN_COLUMNS:
        missing = [c for c in PLAN_COLUMNS if c not in header]
        raise InputError(f"{csv_path}: columns differ from the plan format (missing {missing})")
    meta = json.loads(Path(json_path).read_text())
    n = data.shape[0]
    return ReplayPlan._from_series(meta, data[:, 0], data[:, 1:4], data[:, 4:7], data[:, 7],
                                   data[:, 8:17].reshape(n, 3, 3),
                                   data[:, 17:26].reshape(n, 3, 3))
