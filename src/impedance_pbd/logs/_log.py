"""The demonstration log type and its validation."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.errors import InputError

__all__ = ["DemonstrationLog", "validate_samples", "check_time", "resample_uniform",
           "unit_warnings", "REQUIRED_COLUMNS", "ORIENTATION_COLUMNS", "TORQUE_COLUMNS",
           "TIME_TOLERANCE", "MAX_POSITION", "MAX_FORCE",
           "MAX_SAMPLE_TIME", "MIN_SAMPLE_TIME", "MAX_GAP", "WARN_POSITION", "WARN_SAMPLE_TIME"]

#: Columns every log must have, in the order they are written.
REQUIRED_COLUMNS = ("t", "x", "y", "z", "fx", "fy", "fz")

#: Optional end-effector orientation columns: unit quaternion (ROS order) of the
#: tool frame in the base frame.
ORIENTATION_COLUMNS = ("qx", "qy", "qz", "qw")
#: Optional torque columns: about the tool point, base frame, N m (from a bag's wrench).
TORQUE_COLUMNS = ("tx", "ty", "tz")

#: Largest allowed deviation of a sample interval from the median interval (relative).
TIME_TOLERANCE = 0.01


#: Largest |position| component a demonstration can have, m (beyond: an error).
MAX_POSITION = 100.0
#: Positions beyond this distance from the base are warned about (millimetres?), m.
WARN_POSITION = 5.0
#: Largest |force| component a demonstration can have, N (beyond: an error).
MAX_FORCE = 1e5
#: Longest and shortest allowed (median) sample interval, s.
MAX_SAMPLE_TIME = 1.0
MIN_SAMPLE_TIME = 1e-6
#: Sample intervals of this length or more are warned about (milliseconds?), s.
WARN_SAMPLE_TIME = 0.05
#: Longest interval, in nominal sample intervals, that resampling bridges; a
#: longer gap (a dropout of more than two samples, allowing for jitter) is an error.
MAX_GAP = 3.5


def _sample_label(i: int) -> str:
    return f"sample {i}"


def _time_unit_hint(dt: float) -> str:
    """``" (is t in milliseconds? ...)"`` when ``dt`` makes sense in a smaller unit."""
    for factor, unit in ((1e3, "milliseconds"), (1e6, "microseconds"), (1e9, "nanoseconds")):
        if 1e-4 <= dt / factor < WARN_SAMPLE_TIME:
            opt = {"milliseconds": "ms", "microseconds": "us", "nanoseconds": "ns"}[unit]
            return (f"; is t in {unit}? say so with --time-unit {opt} (or divide it by "
                    f"{factor:.0f}): the log's time is in s")
    return ""


def validate_samples(
    t: np.ndarray,
    position: np.ndarray,
    force: np.ndarray,
    source: str,
    label: Callable[[int], str] = _sample_label,
    uniform: bool = True,
) -> None:
    """Check a log's arrays; raise :class:`InputError` naming file, row and column.

    Parameters
    ----------
    t : array, shape (n,)
        Time, s: finite, strictly increasing, median interval within
        [``MIN_SAMPLE_TIME``, ``MAX_SAMPLE_TIME``] and, if ``uniform``,
        uniformly sampled (every interval within ``TIME_TOLERANCE`` of the
        median interval).
    position : array, shape (n, 3)
        m; finite, every component within ``MAX_POSITION``.
    force : array, shape (n, 3)
        N; finite, every component within ``MAX_FORCE``.
    source : str
        File name (or description) used in messages.
    label : callable
        Maps a 0-based sample index to its place in the source, e.g.
        ``"line 7"`` for a CSV file.
    uniform : bool
        Require uniform sampling (``False``: jitter is checked by
        :func:`check_time` instead).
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
    columns = [("t", t, None)] + [
        (c, arr[:, j], lim) for arr, cols, lim in ((position, AXIS_NAMES, MAX_POSITION),
                                                   (force, ("fx", "fy", "fz"), MAX_FORCE))
        for j, c in enumerate(cols)
    ]
    for name, col, _lim in columns:
        bad = np.nonzero(~np.isfinite(col))[0]
        if len(bad):
            i = int(bad[0])
            raise InputError(
                f"{source}: {label(i)}, column '{name}': expected a finite number, "
                f"got {float(col[i])}"
            )
    for name, col, lim in columns:
        if lim is None:
            continue
        bad = np.nonzero(np.abs(col) > lim)[0]
        if len(bad):
            i = int(bad[0])
            v = float(col[i])
            if lim == MAX_POSITION:
                hint = ("; if the positions are in millimetres, say so with --position-unit mm "
                        "(the log's positions are in m)"
                        if np.abs(position).max() / 1e3 <= WARN_POSITION else "")
                raise InputError(f"{source}: {label(i)}, column '{name}': |{name}| = {abs(v):.4g}"
                                 f" m is beyond {MAX_POSITION:g} m, more than any arm "
                                 f"reaches{hint}")
            raise InputError(f"{source}: {label(i)}, column '{name}': |{name}| = {abs(v):.4g} N "
                             f"is beyond {MAX_FORCE:g} N, more than any contact demonstration "
                             f"applies (the log's forces are in N)")
    dt = np.diff(t)
    bad = np.nonzero(~(dt > 0))[0]
    if len(bad):
        i = int(bad[0]) + 1
        raise InputError(
            f"{source}: {label(i)}, column 't': expected strictly increasing time, "
            f"got {float(t[i])!r} after {float(t[i - 1])!r}"
        )
    med = float(np.median(dt))
    if med > MAX_SAMPLE_TIME:
        raise InputError(f"{source}: column 't': the sample interval is {med:.4g} s, beyond "
                         f"{MAX_SAMPLE_TIME:g} s: too slow for a contact demonstration"
                         f"{_time_unit_hint(med)}")
    if med < MIN_SAMPLE_TIME:
        raise InputError(f"{source}: column 't': the sample interval is {med:.4g} s, below "
                         f"{MIN_SAMPLE_TIME:g} s: no sensor samples that fast (the log's time "
                         f"is in s)")
    if not uniform:
        return
    bad = np.nonzero(np.abs(dt - med) > TIME_TOLERANCE * med)[0]
    if len(bad):
        i = int(bad[0]) + 1
        raise InputError(
            f"{source}: {label(i)}, column 't': expected uniform sampling (interval "
            f"{med:.6g} s within {TIME_TOLERANCE:.0%}), got an interval of {dt[i - 1]:.6g} s "
            f"(impedance_pbd.logs.read_log and resample_uniform resample jittered logs)"
        )


def check_time(t: np.ndarray, source: str,
               label: Callable[[int], str] = _sample_label) -> tuple[float, float, int] | None:
    """Uniform sampling, resamplable jitter, or a gap that is an error.

    Parameters
    ----------
    t : array, shape (n,)
        Strictly increasing time, s (see :func:`validate_samples`).
    source : str
        Names the log in messages.
    label : callable
        0-based sample index -> its place in the source.

    Returns
    -------
    None or (float, float, int)
        ``None`` when every interval lies within ``TIME_TOLERANCE`` of the
        median; otherwise the median interval (s), the largest relative
        deviation of an interval from it and the sample where it occurs.

    Raises
    ------
    InputError
        An interval longer than ``MAX_GAP`` median intervals (a dropout),
        naming the sample after the gap.
    """
    dt = np.diff(np.asarray(t, dtype=float))
    med = float(np.median(dt))
    rel = dt / med
    gaps = np.nonzero(rel > MAX_GAP)[0]
    if len(gaps):
        i = int(gaps[0]) + 1
        raise InputError(f"{source}: {label(i)}, column 't': a gap of {dt[i - 1]:.4g} s "
                         f"({rel[i - 1]:.3g} sample intervals of {med:.4g} s) after t = "
                         f"{float(t[i - 1])!r}: dropouts longer than {MAX_GAP:g} intervals are "
                         f"not interpolated; split the log at the gap")
    dev = np.abs(rel - 1.0)
    k = int(np.argmax(dev))
    if dev[k] <= TIME_TOLERANCE:
        return None
    return med, float(dev[k]), k + 1


def resample_uniform(t: np.ndarray, position: np.ndarray, force: np.ndarray,
                     extra: dict[str, np.ndarray] | None = None, source: str = "<memory>",
                     label: Callable[[int], str] = _sample_label
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray], str]:
    """Linear interpolation of a jittered log onto a uniform time grid.

    The grid starts at ``t[0]`` and ends at ``t[-1]``; its interval is the
    span divided by the number of nominal intervals it holds (each recorded
    interval counts as the whole number of median intervals nearest to it:
    1, or 2 and 3 across dropped samples), so neither the jitter nor dropped
    samples bias it.

    Parameters
    ----------
    t : array, shape (n,)
        Strictly increasing time, s, without gaps beyond ``MAX_GAP``.
    position : array, shape (n, 3)
        m.
    force : array, shape (n, 3)
        N.
    extra : dict of str to array, shape (n,), optional
        Other columns, interpolated the same way.
    source : str
        Names the log in the notice.
    label : callable
        0-based sample index -> its place in the source.

    Returns
    -------
    t, position, force, extra, note
        The resampled arrays and a one-line notice giving the grid, the
        largest jitter (in % of the interval, and where) and the number of
        bridged dropouts.
    """
    t = np.asarray(t, dtype=float)
    dt = np.diff(t)
    med = float(np.median(dt))
    # whole nominal intervals per recorded interval (1; 2 or 3 across a dropout): their sum
    # counts the grid's intervals without the median's bias under jitter
    steps = np.maximum(1.0, np.round(dt / med))
    n_int = int(steps.sum())
    span = float(t[-1] - t[0])
    T = span / n_int
    tg = t[0] + np.arange(n_int + 1) * T
    tg[-1] = t[-1]

    def interp(a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        if a.ndim == 1:
            return np.interp(tg, t, a)
        return np.column_stack([np.interp(tg, t, a[:, j]) for j in range(a.shape[1])])

    dev = np.abs(dt / T - steps)
    k = int(np.argmax(dev))
    dropped = int((steps - 1).sum())
    drop = f", {dropped} dropped sample(s) bridged" if dropped else ""
    note = (f"{source}: timestamps jitter by up to {dev[k]:.1%} of the {T * 1e3:.4g} ms sample "
            f"interval ({label(k + 1)}){drop}; resampled {t.size} samples onto a uniform grid "
            f"of {tg.size} by linear interpolation")
    ex = {k2: interp(v) for k2, v in (extra or {}).items()}
    return tg, interp(position), interp(force), ex, note


def unit_warnings(t: np.ndarray, position: np.ndarray, source: str) -> list[str]:
    """Warnings for values that look like a unit mistake.

    Parameters
    ----------
    t : array, shape (n,)
        Time, s.
    position : array, shape (n, 3)
        m.
    source : str
        Names the log.

    Returns
    -------
    list of str
        Positions beyond ``WARN_POSITION`` m from the origin (millimetres?);
        a median sample interval of ``WARN_SAMPLE_TIME`` s or more
        (milliseconds?).  Each names the likely unit and what to do.
    """
    out = []
    r = float(np.max(np.linalg.norm(np.asarray(position, dtype=float), axis=1)))
    if r > WARN_POSITION:
        out.append(f"{source}: positions reach {r:.4g} m from the origin, beyond any arm's "
                   f"reach: if they are in millimetres, say so with --position-unit mm (the "
                   f"log's positions are in m)")
    med = float(np.median(np.diff(np.asarray(t, dtype=float))))
    if med >= WARN_SAMPLE_TIME:
        out.append(f"{source}: the sample interval is {med:.4g} s ({1 / med:.3g} Hz), too slow "
                   f"for contact dynamics: if t is in milliseconds, say so with --time-unit ms "
                   f"(the log's time is in s)")
    return out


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
        Other numeric columns of the file, by name (ignored by the analysis);
        ``qx, qy, qz, qw`` (all four, unit norm within 1e-6) are the
        end-effector orientation (:attr:`orientation`), ``tx, ty, tz`` the
        torque about the tool point (N m, base frame).
    source : str
        Where the log came from (file name), used in messages.
    notes : tuple of str
        Warnings issued while reading it (resampling, likely unit mistakes).
    """

    t: np.ndarray
    position: np.ndarray
    force: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "<memory>"
    notes: tuple = ()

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
        present = [c for c in ORIENTATION_COLUMNS if c in extra]
        if present and len(present) != 4:
            raise InputError(f"{self.source}: orientation columns {','.join(present)} without "
                             f"the others; expected all of qx,qy,qz,qw or none")
        if present:
            norm = np.sqrt(sum(extra[c] ** 2 for c in ORIENTATION_COLUMNS))
            bad = np.nonzero(~(np.abs(norm - 1.0) <= 1e-6))[0]
            if len(bad):
                i = int(bad[0])
                raise InputError(f"{self.source}: sample {i}: the orientation qx,qy,qz,qw has "
                                 f"norm {norm[i]:.9g}; expected a unit quaternion")
        for a in (t, pos, frc, *extra.values()):
            a.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "force", frc)
        object.__setattr__(self, "extra", extra)
        object.__setattr__(self, "notes", tuple(str(v) for v in self.notes))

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
    def orientation(self) -> np.ndarray | None:
        """End-effector orientation ``(qx, qy, qz, qw)`` per sample, shape (n, 4), or ``None``."""
        if not all(c in self.extra for c in ORIENTATION_COLUMNS):
            return None
        return np.column_stack([self.extra[c] for c in ORIENTATION_COLUMNS])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]``, s."""
        return float(self.t[-1] - self.t[0])

    def columns(self) -> dict[str, np.ndarray]:
        """All columns by name: the required ones in order, then the extra ones."""
        cols = {"t": self.t}
        for j, c in enumerate(AXIS_NAMES):
            cols[c] = self.position[:, j]
        for j, c in enumerate(("fx", "fy", "fz")):
            cols[c] = self.force[:, j]
        cols.update(self.extra)
        return cols
