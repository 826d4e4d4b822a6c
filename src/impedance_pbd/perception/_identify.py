"""Identify a demonstration: recursive estimate, segments, batch estimates, design.

``identify(log, params)`` runs the recursive estimator over the whole log,
cuts the log into segments at the *onsets* of the detected discontinuities,
fits every segment by batch least squares (3.42)-(3.44) and, for the segments
in contact, derives the contact normal (F.2), the surface point, the apparent
and the environment stiffness along the normal and the controller stiffness
(F.3).

A segment is *in contact* when the median norm of its identified force
components exceeds ``params.force_threshold`` -- the same rule for either
detector, so that model-mismatch segments (which carry no contact state) are
classified too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from impedance_pbd.errors import InputError
from impedance_pbd.perception._batch import BatchEstimate, batch_from_vsf
from impedance_pbd.perception._design import (
    contact_normal,
    embed_axes,
    environment_stiffness,
    normal_stiffness,
    normal_stiffness_uncertainty,
    orient_normal,
    stiffness_design,
    surface_point,
)
from impedance_pbd.perception._params import EstimatorParams
from impedance_pbd.perception._recursive import (
    TIME_TOLERANCE,
    Discontinuity,
    RecursiveEstimator,
    RecursiveResult,
    parameter_names,
)
from impedance_pbd.perception._vsf import virtual_soft_finger

__all__ = ["Segment", "Identification", "identify", "LAYOUT_NOTE"]

LAYOUT_NOTE = (
    "K, B, M are in the Theta_I layout of thesis (3.18): element [a][b] is dF_b/dp_a "
    "(row a = position component, column b = force component, both in the order of 'axes'); "
    "c[b] is the bias of force component b. Forces are applied by the end-effector to the "
    "environment. null means infinite or undefined."
)


@dataclass(frozen=True)
class Segment:
    """A part of the log between two discontinuities (inclusive sample range).

    Attributes
    ----------
    index : int
    start_index, end_index : int
        First and last sample (inclusive).
    start_time, end_time : float
        s.
    in_contact : bool
        Median force norm above ``force_threshold``.
    median_force_norm : float
        N.
    batch : BatchEstimate or None
        None when the segment is too short for the regression.
    normal : ndarray, shape (3,) or None
        Outward unit contact normal (F.2), base frame (contact segments).
    singular_values : ndarray, shape (d,) or None
        Of the batch stiffness block, N/m.
    surface_point : ndarray, shape (3,) or None
        Point where the model's normal force vanishes, m; components outside
        the identified axes are the segment's mean position.
    surface_offset : float or None
        ``normal . surface_point``, m.
    apparent_stiffness : float or None
        ``n^T K n``, environment in series with the VSF, N/m.
    apparent_stiffness_uncertainty : float or None
        Half-width over the ellipsoid (3.28), N/m.
    environment_stiffness : float or None
        ``k_E = k_app K_v / (K_v - k_app)``, N/m (``inf`` when ``k_app >= K_v``).
    environment_stiffness_uncertainty : float or None
        Linearised half-width, N/m (``inf`` when unbounded).
    environment_stiffness_interval : (float, float) or None
        ``k_E`` at ``k_app -+ sigma``, N/m.
    stiffness_design : ndarray, shape (3, 3) or None
        ``K_x = k_f n n^T + k_p (I - n n^T)`` (F.3), N/m.
    """

    index: int
    start_index: int
    end_index: int
    start_time: float
    end_time: float
    in_contact: bool
    median_force_norm: float
    batch: BatchEstimate | None
    normal: np.ndarray | None = None
    singular_values: np.ndarray | None = None
    surface_point: np.ndarray | None = None
    surface_offset: float | None = None
    apparent_stiffness: float | None = None
    apparent_stiffness_uncertainty: float | None = None
    environment_stiffness: float | None = None
    environment_stiffness_uncertainty: float | None = None
    environment_stiffness_interval: tuple[float, float] | None = None
    stiffness_design: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        return self.end_index - self.start_index + 1

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (see :meth:`Identification.to_dict`)."""
        b = self.batch
        batch = None
        if b is not None:
            batch = {
                "c": b.c, "K": b.K, "B": b.B, "M": b.M,
                "sigma_c": b.sigma_c, "sigma_K": b.sigma_K, "sigma_B": b.sigma_B,
                "sigma_M": b.sigma_M,
                "n_rows": b.n_rows, "rank": b.rank, "residual_rms": b.residual_rms,
            }
        return {
            "index": self.index,
            "start_index": self.start_index,
            "end_index": self.end_index,
            "start_time": self.start_time,
            "end_time": self.end_time,
            "n_samples": self.n_samples,
            "in_contact": self.in_contact,
            "median_force_norm": self.median_force_norm,
            "batch": batch,
            "normal": self.normal,
            "singular_values": self.singular_values,
            "surface_point": self.surface_point,
            "surface_offset": self.surface_offset,
            "apparent_stiffness": self.apparent_stiffness,
            "apparent_stiffness_uncertainty": self.apparent_stiffness_uncertainty,
            "environment_stiffness": self.environment_stiffness,
            "environment_stiffness_uncertainty": self.environment_stiffness_uncertainty,
            "environment_stiffness_interval": (
                list(self.environment_stiffness_interval)
                if self.environment_stiffness_interval is not None else None
            ),
            "stiffness_design": self.stiffness_design,
        }


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    params : EstimatorParams
    k_f, k_p : float
        Controller stiffness along / across the normal used for ``K_x``, N/m.
    source : str
        Where the log came from.
    n_samples : int
    sample_time : float
        s.
    t_start, t_end : float
        s.
    recursive : RecursiveResult
        Per-sample recursive estimates (decimated as requested).
    discontinuities : tuple of Discontinuity
    segments : tuple of Segment
    time : ndarray, shape (n_samples,)
        Full-rate time of the log (for plotting), s.
    force : ndarray, shape (n_samples, d)
        Full-rate identified force components, N.
    """

    params: EstimatorParams
    k_f: float
    k_p: float
    source: str
    n_samples: int
    sample_time: float
    t_start: float
    t_end: float
    recursive: RecursiveResult
    discontinuities: tuple[Discontinuity, ...]
    segments: tuple[Segment, ...]
    time: np.ndarray
    force: np.ndarray

    @property
    def contact_segments(self) -> tuple[Segment, ...]:
        return tuple(s for s in self.segments if s.in_contact)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (``identification.json``).

        Keys: ``format``, ``version``, ``source``, ``n_samples``,
        ``sample_time``, ``t_start``, ``t_end``, ``axes``, ``layout``,
        ``parameter_names``, ``parameters`` (all of :class:`EstimatorParams` plus
        ``k_f``, ``k_p``), ``discontinuities`` (list of ``kind``,
        ``onset_index``, ``onset_time``, ``detection_index``,
        ``detection_time``, ``provisional``) and ``segments`` (list of
        :meth:`Segment.to_dict`).
        """
        prm = self.params.to_dict()
        prm["k_f"] = self.k_f
        prm["k_p"] = self.k_p
        return {
            "format": "impedance-pbd identification",
            "version": 1,
            "source": self.source,
            "n_samples": self.n_samples,
            "sample_time": self.sample_time,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "axes": self.params.axis_names,
            "layout": LAYOUT_NOTE,
            "parameter_names": parameter_names(self.params.axes),
            "parameters": prm,
            "discontinuities": [
                {
                    "kind": d.kind,
                    "onset_index": d.onset_index,
                    "onset_time": d.onset_time,
                    "detection_index": d.detection_index,
                    "detection_time": d.detection_time,
                    "provisional": d.provisional,
                }
                for d in self.discontinuities
            ],
            "segments": [s.to_dict() for s in self.segments],
        }


def _as_arrays(log: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    try:
        t = np.asarray(log.t, dtype=float)
        pos = np.asarray(log.position, dtype=float)
        frc = np.asarray(log.force, dtype=float)
    except AttributeError:
        raise InputError(
            "log: expected a DemonstrationLog (attributes t, position, force), "
            f"got {type(log).__name__}"
        ) from None
    source = str(getattr(log, "source", "") or "<log>")
    return t, pos, frc, source


def identify(
    log: Any,
    params: EstimatorParams | None = None,
    k_f: float = 200.0,
    k_p: float = 2000.0,
    decimation: int = 1,
) -> Identification:
    """Identify the contact impedance of a demonstration.

    Parameters
    ----------
    log : DemonstrationLog
        Anything with ``t`` (n,), ``position`` (n, 3), ``force`` (n, 3) and
        optionally ``source``; time uniformly sampled with
        ``params.sample_time``.
    params : EstimatorParams
        Estimator settings (default: the thesis's experiments).
    k_f, k_p : float
        Controller stiffness along / across the contact normal for
        ``K_x`` (F.3), N/m.
    decimation : int
        Keep every ``decimation``-th recursive output.

    Returns
    -------
    Identification
    """
    prm = params if params is not None else EstimatorParams()
    t, pos, frc, source = _as_arrays(log)
    for name, v in (("k_f", k_f), ("k_p", k_p)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise InputError(f"{name}: expected a positive finite stiffness in N/m, got {v!r}")
    n = len(t)
    need = prm.n_regressors + 2
    if n < need:
        raise InputError(
            f"{source}: expected at least {need} samples for the regression with "
            f"{prm.n_axes} axes, got {n}"
        )
    if n >= 2:
        dt = float(np.median(np.diff(t)))
        if abs(dt - prm.sample_time) > TIME_TOLERANCE * prm.sample_time:
            raise InputError(
                f"{source}: sample interval {dt:.6g} s differs from params.sample_time "
                f"{prm.sample_time:g} s; set EstimatorParams(sample_time={dt:.6g})"
            )
    est = RecursiveEstimator(prm)
    try:
        rec = est.run(t, pos, frc, decimation=decimation)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    ax = list(prm.axes)
    f_ax = frc[:, ax]
    p_vsf = pos[:, ax] + virtual_soft_finger(f_ax, prm.K_v, prm.B_v, prm.sample_time)
    fnorm = np.linalg.norm(f_ax, axis=1)

    bounds = sorted({d.onset_index for d in rec.discontinuities if 0 <= d.onset_index < n - 1})
    starts = [0] + [b + 1 for b in bounds]
    ends = bounds + [n - 1]
    segments: list[Segment] = []
    for s0, s1 in zip(starts, ends, strict=True):
        if s1 < s0:
            continue
        segments.append(
            _segment(len(segments), s0, s1, t, pos, p_vsf, f_ax, fnorm, prm, k_f, k_p)
        )
    return Identification(
        params=prm,
        k_f=float(k_f),
        k_p=float(k_p),
        source=source,
        n_samples=n,
        sample_time=prm.sample_time,
        t_start=float(t[0]),
        t_end=float(t[-1]),
        recursive=rec,
        discontinuities=rec.discontinuities,
        segments=tuple(segments),
        time=t,
        force=f_ax,
    )


def _segment(
    index: int,
    s0: int,
    s1: int,
    t: np.ndarray,
    pos: np.ndarray,
    p_vsf: np.ndarray,
    f_ax: np.ndarray,
    fnorm: np.ndarray,
    prm: EstimatorParams,
    k_f: float,
    k_p: float,
) -> Segment:
    med = float(np.median(fnorm[s0 : s1 + 1]))
    in_contact = med > prm.force_threshold
    batch = None
    if s1 + 1 - (s0 + 2) >= prm.n_regressors:
        batch = batch_from_vsf(p_vsf, f_ax, prm.sample_time, prm.A, s0, s1 + 1, prm.rcond,
                               prm.residual_floor)
    base = Segment(index, s0, s1, float(t[s0]), float(t[s1]), bool(in_contact), med, batch)
    if not in_contact or batch is None:
        return base
    n_d, sv, _ = contact_normal(batch.K)
    n_d = orient_normal(n_d, f_ax[s0 : s1 + 1].mean(axis=0))
    k_app = normal_stiffness(batch.K, n_d)
    sig_app = normal_stiffness_uncertainty(n_d, batch.S, batch.R_inv, prm.A)
    k_E, sig_E, interval = environment_stiffness(k_app, sig_app, prm.K_v)
    ref = p_vsf[s0 : s1 + 1].mean(axis=0)
    pt_d, _ = surface_point(batch.c, batch.K, n_d, ref)
    normal3 = embed_axes(n_d, prm.axes, 0.0)
    point3 = embed_axes(pt_d, prm.axes, pos[s0 : s1 + 1].mean(axis=0))
    return Segment(
        index, s0, s1, float(t[s0]), float(t[s1]), True, med, batch,
        normal=normal3,
        singular_values=sv,
        surface_point=point3,
        surface_offset=float(normal3 @ point3),
        apparent_stiffness=k_app,
        apparent_stiffness_uncertainty=sig_app,
        environment_stiffness=k_E,
        environment_stiffness_uncertainty=sig_E,
        environment_stiffness_interval=interval,
        stiffness_design=stiffness_design(normal3, k_f, k_p),
    )
