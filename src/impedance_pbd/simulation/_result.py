"""The simulator's time-series result.

Layout: every signal is an array of shape ``(n_samples, n_dims)`` (scalars
``(n_samples,)``) on the time grid ``t``.  Column names used by the CSV and
Parquet files (:meth:`SimResult.columns`) are the field name with an axis or
joint suffix: ``q_1, q_2``, ``x_x, x_y, x_z``, ``force_x`` ...
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.errors import InputError

__all__ = ["SimResult"]

_JOINT = ("1", "2")
_AXIS = tuple(AXIS_NAMES)

# name -> suffixes (None = scalar); the order is the column order of the files
_SIGNALS: dict[str, tuple[str, ...] | None] = {
    "t": None,
    "q": _JOINT,
    "qd": _JOINT,
    "theta": _JOINT,
    "thetad": _JOINT,
    "joint_torque": _JOINT,
    "motor_torque": _JOINT,
    "x": _AXIS,
    "xd": _AXIS,
    "force": _AXIS,
    "normal_force": None,
    "hand_force": _AXIS,
    "phase": None,
    "gain_blend": None,
    "x_ref": _AXIS,
    "xd_ref": _AXIS,
    "theta_ref": _JOINT,
    "thetad_ref": _JOINT,
    "thetadd_ref": _JOINT,
    "hand_position": _AXIS,
    "q_ref": _JOINT,
}


@dataclass(frozen=True)
class SimResult:
    """Result of one closed-loop simulation (all SI).

    Attributes
    ----------
    t : (n,) s
    q, qd : (n, 2) link positions (rad) and velocities (rad/s)
    theta, thetad : (n, 2) motor positions (rad, reflected to the link side) and velocities
    joint_torque : (n, 2) ``tau = K (theta - q) (+ D (thetad - qd))``, N m
    motor_torque : (n, 2) ``tau_m`` after saturation, N m
    x, xd : (n, 3) end-effector position ``Lambda(q)`` (m) and velocity (m/s)
    force : (n, 3) force the end-effector applies **to the environment**, N
        (the identification's ``f``; the reaction on the robot is ``-force``,
        thesis (4.31))
    normal_force : (n,) its magnitude along the surface normal, N (>= 0)
    hand_force : (n, 3) force of the virtual hand on the end-effector, N
    phase : (n,) hysteresis switch Q (0 free, 1 constrained motion)
    gain_blend : (n,) Q filtered by (5.1) (the gain blend s)
    x_ref, xd_ref : (n, 3) Cartesian reference, m, m/s
    theta_ref, thetad_ref, thetadd_ref : (n, 2) motor-side reference
    hand_position : (n, 3) hand path x_h, m (zeros without a hand)
    q_ref : (n, 2) desired link trajectory q_d (rad; zeros if not given), recorded only
    metadata : dict
        Scenario name, robot, controller settings (JSON-able).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    theta: np.ndarray
    thetad: np.ndarray
    joint_torque: np.ndarray
    motor_torque: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    force: np.ndarray
    normal_force: np.ndarray
    hand_force: np.ndarray
    phase: np.ndarray
    gain_blend: np.ndarray
    x_ref: np.ndarray
    xd_ref: np.ndarray
    theta_ref: np.ndarray
    thetad_ref: np.ndarray
    thetadd_ref: np.ndarray
    hand_position: np.ndarray
    q_ref: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    def _repr_html_(self) -> str:
        from impedance_pbd._html import fmt, html_summary

        iv = self.contact_intervals()
        facts = [("samples", f"{self.n_samples}, step {fmt(self.time_step, 's')}"),
                 ("duration", fmt(float(self.t[-1] - self.t[0]) if self.n_samples else 0.0,
                                  "s")),
                 ("contact intervals", "; ".join(f"{a:.3f}-{b:.3f} s" for a, b in iv) or "none"),
                 ("max normal force", fmt(float(self.normal_force.max()) if self.n_samples
                                          else None, "N")),
                 ("metadata", ", ".join(f"{k}={v}" for k, v in self.metadata.items()) or "-")]
        return html_summary("Simulation result", facts)

    @property
    def time_step(self) -> float:
        """Sample time, s."""
        return float(self.t[1] - self.t[0]) if self.n_samples > 1 else 0.0

    @property
    def position_error(self) -> np.ndarray:
        """Link-side Cartesian error ``Lambda(q) - x_ref``, (n, 3), m."""
        return self.x - self.x_ref

    @property
    def reaction_force(self) -> np.ndarray:
        """Force of the environment on the end-effector, ``f_ext = -force`` (4.31), (n, 3), N."""
        return -self.force

    @property
    def joint_error(self) -> np.ndarray:
        """Link-side joint error ``q - q_ref``, (n, 2), rad."""
        return self.q - self.q_ref

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (n,) in file order (see the module docstring)."""
        out: dict[str, np.ndarray] = {}
        for name, suffixes in _SIGNALS.items():
            a = getattr(self, name)
            if suffixes is None:
                out[name] = np.asarray(a, dtype=np.float64)
            else:
                for j, s in enumerate(suffixes):
                    out[f"{name}_{s}"] = np.asarray(a[:, j], dtype=np.float64)
        return out

    @classmethod
    def from_columns(cls, cols: dict[str, np.ndarray],
                     metadata: dict[str, Any] | None = None,
                     source: str = "columns") -> SimResult:
        """Inverse of :meth:`columns`; raises InputError naming a missing column."""
        kw: dict[str, Any] = {}
        for name, suffixes in _SIGNALS.items():
            keys = [name] if suffixes is None else [f"{name}_{s}" for s in suffixes]
            for key in keys:
                if key not in cols:
                    raise InputError(f"{source}: missing column {key!r}")
            if suffixes is None:
                kw[name] = np.asarray(cols[name], dtype=np.float64)
            else:
                kw[name] = np.column_stack([np.asarray(cols[k], dtype=np.float64)
                                            for k in keys])
        return cls(**kw, metadata=dict(metadata or {}))

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write a CSV file (header + 17-significant-digit rows; bit-exact round trip)."""
        from impedance_pbd.logs._results import write_csv

        write_csv(self, path)

    def to_parquet(self, path: str | os.PathLike) -> None:
        """Write a Parquet file (metadata as JSON in the schema metadata)."""
        from impedance_pbd.logs._results import write_parquet

        write_parquet(self, path)

    @classmethod
    def from_csv(cls, path: str | os.PathLike) -> SimResult:
        """Read a file written by :meth:`to_csv`."""
        from impedance_pbd.logs._results import read_csv

        return read_csv(path)

    @classmethod
    def from_parquet(cls, path: str | os.PathLike) -> SimResult:
        """Read a file written by :meth:`to_parquet`."""
        from impedance_pbd.logs._results import read_parquet

        return read_parquet(path)

    def contact_intervals(self, threshold: float = 0.0) -> list[tuple[float, float]]:
        """Intervals (s) during which ``normal_force > threshold``.

        An interval still open at the end closes at the last sample.
        """
        on = self.normal_force > threshold
        out: list[tuple[float, float]] = []
        k = 0
        n = on.shape[0]
        while k < n:
            if on[k]:
                j = k
                while j + 1 < n and on[j + 1]:
                    j += 1
                out.append((float(self.t[k]), float(self.t[j])))
                k = j + 1
            else:
                k += 1
        return out

    def slice(self, start: float, stop: float) -> SimResult:
        """Samples with ``start <= t <= stop`` (a new result)."""
        m = (self.t >= start) & (self.t <= stop)
        kw = {f.name: getattr(self, f.name)[m] for f in fields(self) if f.name != "metadata"}
        return SimResult(**kw, metadata=dict(self.metadata))

    def equals(self, other: SimResult) -> bool:
        """Bit-for-bit equality of every signal."""
        return all(np.array_equal(getattr(self, n), getattr(other, n)) for n in _SIGNALS)
