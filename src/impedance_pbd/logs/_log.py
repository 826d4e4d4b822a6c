"""The demonstration log type and its validation."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd.errors import InputError

__all__ = ["DemonstrationLog", "validate_samples", "REQUIRED_COLUMNS", "TIME_TOLERANCE"]

#: Columns every log must have, in the order they are written.
REQUIRED_COLUMNS = ("t", "x", "y", "z", "fx", "fy", "fz")

#: Largest allowed deviation of a sample interval from the median interval (relative).
TIME_TOLERANCE = 0.01


def _sample_label(i: int) -> str:
    return f"sample {i}"


def validate_samples(
    t: np.ndarray,
    position: np.ndarray,
    force: np.ndarray,
    source: str,
    label: Callable[[int], str] = _sample_label,
) -> None:
    """Check a log's arrays; raise :class:`InputError` naming file, row and column.

    Parameters
    ----------
    t : array, shape (n,)
        Time, s: finite, strictly increasing and uniformly sampled (every
        interval within ``TIME_TOLERANCE`` of the median interval).
    position, force : array, shape (n, 3)
        Finite.
    source : str
        File name (or description) used in messages.
    label : callable
        Maps a 0-based sample index to its place in the source, e.g.
        ``"line 7"`` for a CSV file.
    """
    t = np.asarray(t)
    position = np.asarray(position)
    force = np.asarray(force)
    n = t.shape[0] if t.ndim == 1 else -1
    if t.ndim != 1 or position.shape != (n, 3) or force.shape != (n, 3):
        raise InputError(
            f"{source}: expected t (n,), position (n, 3), force (n, 3), got "
            f"{t.shape}, {position.shape}, {force.shape}"
        )
    if n < 2:
        raise InputError(f"{source}: expected at least 2 samples, got {n}")
    for name, col in [("t", t)] + [
        (c, arr[:, j]) for arr, cols in ((position, "xyz"), (force, ("fx", "fy", "fz")))
        for j, c in enumerate(cols)
    ]:
        bad = np.nonzero(~np.isfinite(col))[0]
        if len(bad):
            i = int(bad[0])
            raise InputError(
                f"{source}: {label(i)}, column '{name}': expected a finite number, "
                f"got {float(col[i])}"
            )
    dt = np.diff(t)
    bad = np.nonzero(~(dt > 0))[0]
    if len(bad):
        i = int(bad[0]) + 1
        raise InputError(
            f"{source}: {label(i)}, column 't': expected strictly increasing time, "
            f"got {float(t[i])!r} after {float(t[i - 1])!r}"
        )
    med = float(np.median(dt))
    bad = np.nonzero(np.abs(dt - med) > TIME_TOLERANCE * med)[0]
    if len(bad):
        i = int(bad[0]) + 1
        raise InputError(
            f"{source}: {label(i)}, column 't': expected uniform sampling (interval "
            f"{med:.6g} s within {TIME_TOLERANCE:.0%}), got an interval of {dt[i - 1]:.6g} s"
        )


@dataclass(frozen=True)
class DemonstrationLog:
    """A recorded demonstration: end-effector position and force over time.

    Attributes
    ----------
    t : ndarray, shape (n_samples,)
        Time, s; strictly increasing, uniformly sampled.
    position : ndarray, shape (n_samples, 3)
        End-effector position in the base frame, m.
    force : ndarray, shape (n_samples, 3)
        Force the end-effector exerts *on the environment*, base frame, N
        (pressing down on a floor whose outward normal is +z gives fz < 0).
    extra : dict of str to ndarray, shape (n_samples,)
        Other numeric columns of the file, by name (ignored by the analysis).
    source : str
        Where the log came from (file name), used in messages.
    """

    t: np.ndarray
    position: np.ndarray
    force: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t, dtype=np.float64)
        pos = np.ascontiguousarray(self.position, dtype=np.float64)
        frc = np.ascontiguousarray(self.force, dtype=np.float64)
        validate_samples(t, pos, frc, self.source)
        extra = {}
        for k, v in dict(self.extra).items():
            a = np.ascontiguousarray(v, dtype=np.float64)
            if a.shape != t.shape:
                raise InputError(
                    f"{self.source}: extra column {k!r}: expected shape {t.shape}, got {a.shape}"
                )
            if k in REQUIRED_COLUMNS:
                raise InputError(f"{self.source}: extra column {k!r} clashes with a required one")
            extra[str(k)] = a
        for a in (t, pos, frc, *extra.values()):
            a.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "force", frc)
        object.__setattr__(self, "extra", extra)

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def sample_time(self) -> float:
        """Mean sample interval ``(t[-1] - t[0]) / (n - 1)``, rounded to 12 digits, s.

        (Validation guarantees every interval is within 1 % of the median.)
        """
        return float(f"{(self.t[-1] - self.t[0]) / (self.n_samples - 1):.12g}")

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]``, s."""
        return float(self.t[-1] - self.t[0])

    def columns(self) -> dict[str, np.ndarray]:
        """All columns by name: the required ones in order, then the extra ones."""
        cols = {"t": self.t}
        for j, c in enumerate("xyz"):
            cols[c] = self.position[:, j]
        for j, c in enumerate(("fx", "fy", "fz")):
            cols[c] = self.force[:, j]
        cols.update(self.extra)
        return cols
