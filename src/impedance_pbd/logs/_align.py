"""Streams at different rates aligned on one uniform grid.

A ROS recording holds the pose at 200-500 Hz and the wrench at 1 kHz, each
with its own irregular stamps.  :func:`align_streams` puts them on one uniform
grid over the span where every stream has data: its interval is the fastest
stream's (or given), values are interpolated linearly (quaternions by slerp).
A gap longer than ``max_gap`` intervals of a stream (a dropout) is an error
naming the stream and the time, since interpolating across it would invent
motion or force.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance_pbd.errors import InputError
from impedance_pbd.logs._frames import slerp
from impedance_pbd.logs._log import MAX_GAP

__all__ = ["Stream", "StreamStats", "align_streams", "stream_stats"]


@dataclass(frozen=True)
class Stream:
    """One time series of a recording.

    Attributes
    ----------
    name : str
        Where it came from (topic, dataset), used in messages.
    t : array, shape (n,)
        Stamps, s (sorted on construction; duplicates dropped).
    values : dict of str to array, shape (n, k)
        Signals; a key named ``"orientation"`` (k = 4, ``qx,qy,qz,qw``) is
        interpolated by slerp, every other one linearly.
    """

    name: str
    t: np.ndarray
    values: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        if t.size < 2:
            raise InputError(f"{self.name}: expected at least 2 messages, got {t.size}")
        if not np.all(np.isfinite(t)):
            raise InputError(f"{self.name}: a stamp is not finite")
        keep: slice | np.ndarray
        if np.all(np.diff(t) > 0):  # the usual case: no copies
            order, keep = None, slice(None)
        else:
            order = np.argsort(t, kind="stable")
            t = t[order]
            keep = np.concatenate([[True], np.diff(t) > 0])
        vals = {}
        for k, v in self.values.items():
            a = np.asarray(v, dtype=float).reshape(t.size, -1)
            if order is not None:
                a = a[order][keep]
            bad = np.nonzero(~np.all(np.isfinite(a), axis=1))[0]
            if len(bad):
                i = int(bad[0]) if order is None else int(order[keep][bad[0]])
                raise InputError(f"{self.name}: message {i} ('{k}') holds NaN or Inf")
            vals[k] = a
        object.__setattr__(self, "t", t[keep])
        object.__setattr__(self, "values", vals)
        if self.t.size < 2:
            raise InputError(f"{self.name}: expected at least 2 distinct stamps")


@dataclass(frozen=True)
class StreamStats:
    """Timing of one stream.

    Attributes
    ----------
    name : str
    n : int
        Messages.
    rate_hz : float
        ``1 / median interval``.
    t_start, t_end : float
        s.
    jitter : float
        Largest deviation of an interval from the median, relative to it.
    largest_gap : float
        Longest interval, s.
    largest_gap_at : float
        Stamp before it, s.
    """

    name: str
    n: int
    rate_hz: float
    t_start: float
    t_end: float
    jitter: float
    largest_gap: float
    largest_gap_at: float

    def to_dict(self) -> dict:
        return {"name": self.name, "messages": self.n, "rate_hz": self.rate_hz,
                "t_start": self.t_start, "t_end": self.t_end, "jitter": self.jitter,
                "largest_gap_s": self.largest_gap, "largest_gap_at": self.largest_gap_at}


def stream_stats(s: Stream) -> StreamStats:
    """Rate, jitter and largest gap of a stream.

    Parameters
    ----------
    s : Stream

    Returns
    -------
    StreamStats
    """
    dt = np.diff(s.t)
    med = float(np.median(dt))
    k = int(np.argmax(dt))
    return StreamStats(s.name, int(s.t.size), 1.0 / med, float(s.t[0]), float(s.t[-1]),
                       float(np.max(np.abs(dt / med - 1.0))), float(dt[k]), float(s.t[k]))


def align_streams(streams: list[Stream], rate_hz: float | None = None, max_gap: float = MAX_GAP,
                  t0: float | None = None, columns: tuple[str, ...] = ()
                  ) -> tuple[np.ndarray, dict[str, np.ndarray], list[StreamStats]]:
    """Interpolate streams onto one uniform grid over their common span.

    Parameters
    ----------
    streams : list of Stream
    rate_hz : float, optional
        Grid rate, Hz (default: the fastest stream's, from the span over the
        number of its nominal intervals, so that jitter does not bias it).
    max_gap : float
        Longest interval of a stream, in its median intervals, that is
        interpolated across; a longer one inside the common span is an error.
    t0 : float, optional
        Subtracted from the grid's times (e.g. the recording's start), s.
    columns : tuple of str
        Signals stored column by column (Fortran order: each column
        contiguous, so that it can become a log's extra column without a
        copy); the values are the same either way.

    Returns
    -------
    t : array, shape (m,)
        Grid, s (minus ``t0``).
    values : dict of str to array, shape (m, k)
        Every stream's signals on the grid (keys must differ between streams).
    stats : list of StreamStats
        One per stream.

    Raises
    ------
    InputError
        No overlap between the streams (naming their spans), a gap beyond
        ``max_gap`` (naming the stream and the time), fewer than 2 grid samples.
    """
    if not streams:
        raise InputError("no streams to align")
    stats = [stream_stats(s) for s in streams]
    lo = max(float(s.t[0]) for s in streams)
    hi = min(float(s.t[-1]) for s in streams)
    off = 0.0 if t0 is None else float(t0)
    if not hi > lo:
        spans = "; ".join(f"{s.name}: {s.t[0] - off:.6g}-{s.t[-1] - off:.6g} s" for s in streams)
        raise InputError(f"the streams do not overlap in time ({spans}); expected pose and "
                         f"wrench recorded over the same span")
    for s, st in zip(streams, stats, strict=True):
        dt = np.diff(s.t)
        med = 1.0 / st.rate_hz
        inside = (s.t[1:] > lo) & (s.t[:-1] < hi)
        bad = np.nonzero(inside & (dt > max_gap * med))[0]
        if len(bad):
            i = int(bad[0])
            raise InputError(f"{s.name}: a gap of {dt[i]:.4g} s ({dt[i] / med:.3g} intervals of "
                             f"{med * 1e3:.4g} ms) after t = {s.t[i] - off:.6f} s (message "
                             f"{i + 1}): dropouts longer than {max_gap:g} intervals are not "
                             f"interpolated; cut the recording there")
    if rate_hz is None:
        fast = max(range(len(streams)), key=lambda j: stats[j].rate_hz)
        s = streams[fast]
        dt = np.diff(s.t)
        steps = np.maximum(1.0, np.round(dt * stats[fast].rate_hz))
        T = float(s.t[-1] - s.t[0]) / float(steps.sum())
    else:
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise InputError(f"--rate: expected a positive rate in Hz, got {rate_hz!r}")
        T = 1.0 / float(rate_hz)
    n = int(np.floor((hi - lo) / T * (1 + 1e-12))) + 1
    if n < 2:
        raise InputError(f"the streams overlap for only {hi - lo:.4g} s: fewer than 2 samples "
                         f"at {1 / T:.4g} Hz")
    tg = lo + np.arange(n) * T
    out: dict[str, np.ndarray] = {}
    for s in streams:
        for k, v in s.values.items():
            if k in out:
                raise InputError(f"{s.name}: signal '{k}' is given by two streams")
            a = np.empty((n, v.shape[1]), order="F" if k in columns else "C")
            for c0 in range(0, n, CHUNK):  # bounded temporaries on long recordings
                c = slice(c0, min(n, c0 + CHUNK))
                if k == "orientation":
                    a[c] = slerp(tg[c], s.t, v)
                else:
                    for j in range(v.shape[1]):
                        a[c, j] = np.interp(tg[c], s.t, v[:, j])
            out[k] = a
    return (tg if t0 is None else tg - off), out, stats


#: Grid samples interpolated at a time (bounds the temporaries of long recordings).
CHUNK = 1 << 16
