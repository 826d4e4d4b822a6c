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

from impedance_pbd import defaults as D
from impedance_pbd.errors import InputError
from impedance_pbd.perception._batch import BatchEstimate, batch_from_vsf
from impedance_pbd.perception._design import (
    contact_normal,
    embed_axes,
    environment_stiffness,
    normal_stiffness_uncertainty,
    orient_normal,
    stiffness_design,
    surface_point,
)
from impedance_pbd.perception._params import EstimatorParams
from impedance_pbd.perception._quality import excitation, linear_stderr, z_value
from impedance_pbd.perception._recursive import (
    TIME_TOLERANCE,
    Discontinuity,
    RecursiveEstimator,
    RecursiveResult,
    parameter_names,
)
from impedance_pbd.perception._vsf import virtual_soft_finger

__all__ = ["Segment", "Identification", "identify", "data_axes", "force_boundaries",
           "no_contact_level", "LAYOUT_NOTE"]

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
    quality : dict or None
        What the data support (contact segments): ``excitation``
        (principal directions of the VSF motion, base frame, with their RMS
        amplitude and noise in m and whether each is excited),
        ``unexcited_directions``, ``normal_excitation`` (fraction of the
        normal in the excited subspace), ``force_normal`` and
        ``normal_force_angle_deg`` (the mean contact force's direction and its
        angle to the normal), and, when the normal is excited,
        ``apparent_stiffness_stderr`` / ``_interval`` (N/m) and
        ``surface_offset_stderr`` / ``_interval`` (m) at ``confidence``.
    warnings : tuple of str
        What this segment's result cannot be trusted for.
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
    quality: dict[str, Any] | None = None
    warnings: tuple[str, ...] = ()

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
            **(self.quality or {}),
            "warnings": list(self.warnings),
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
    warnings : tuple of str
        Every result the data cannot support (all segments).
    merged_discontinuities : tuple of Discontinuity
        Model-mismatch detections inside one physical contact that one
        linear model explains (a change of excitation, not of environment):
        not segment boundaries.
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
    warnings: tuple[str, ...] = ()
    merged_discontinuities: tuple[Discontinuity, ...] = ()

    @property
    def contact_segments(self) -> tuple[Segment, ...]:
        return tuple(s for s in self.segments if s.in_contact)

    def _repr_html_(self) -> str:
        from impedance_pbd._html import fmt, html_summary

        facts = [("source", self.source), ("samples", f"{self.n_samples} at "
                                                    f"{1.0 / self.sample_time:.4g} Hz"),
                 ("axes", self.params.axis_names), ("detector", self.params.detector),
                 ("discontinuities", str(len(self.discontinuities))),
                 ("warnings", str(len(self.warnings)))]
        rows = [(f"{s.start_time:.3f}-{s.end_time:.3f}", "contact" if s.in_contact else "free",
                 fmt(s.apparent_stiffness), fmt(s.environment_stiffness),
                 fmt(None if s.normal is None else [round(float(v), 3) for v in s.normal]),
                 fmt(s.surface_offset, "m"))
                for s in self.segments]
        return html_summary("Identification", facts,
                            ("segment [s]", "", "k_app [N/m]", "k_E [N/m]", "normal", "surface"),
                            rows)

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
            "discontinuities": [_event_dict(d) for d in self.discontinuities],
            "segments": [s.to_dict() for s in self.segments],
            "merged_discontinuities": [_event_dict(d) for d in self.merged_discontinuities],
            "warnings": list(self.warnings),
        }


def _event_dict(d: Discontinuity) -> dict[str, Any]:
    return {"kind": d.kind, "onset_index": d.onset_index, "onset_time": d.onset_time,
            "detection_index": d.detection_index, "detection_time": d.detection_time,
            "provisional": d.provisional}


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


def data_axes(position: np.ndarray, force: np.ndarray,
              force_threshold: float = D.FORCE_THRESHOLD, motion: float = 1e-3
              ) -> tuple[int, ...]:
    """The axes a log's data span: those along which the tip moved or pushed.

    An axis is identified when the end-effector's position along it spans
    more than ``motion`` (1 mm) or its force more than ``force_threshold``;
    a planar log gives its plane, a 3-D one ``xyz``.  At least one axis (the
    one with the largest force range) is returned.

    Parameters
    ----------
    position, force : array, shape (n, 3)
        m, N.
    force_threshold : float
        N.
    motion : float
        m.

    Returns
    -------
    tuple of int
    """
    pos = np.asarray(position, dtype=float)
    frc = np.asarray(force, dtype=float)
    span_p = np.ptp(pos, axis=0) if len(pos) else np.zeros(3)
    span_f = np.ptp(frc, axis=0) if len(frc) else np.zeros(3)
    axes = tuple(i for i in range(3) if span_p[i] > motion or span_f[i] > force_threshold)
    return axes if axes else (int(np.argmax(span_f)),)


def _checked_inputs(log: Any, params: EstimatorParams | None, k_f: float, k_p: float):
    """The log's arrays and the estimator settings at its own sample interval.

    Returns ``(params, t, position, force, source)``; refuses non-positive
    stiffnesses, too short logs and time that does not increase.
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
    dt = float(np.median(np.diff(t)))
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"{source}: expected strictly increasing time, got a median "
                         f"interval of {dt!r} s")
    if abs(dt - prm.sample_time) > TIME_TOLERANCE * prm.sample_time:
        prm = prm.replace(sample_time=dt, max_kappa_window=max(prm.max_kappa_window, 2 * dt))
    return prm, t, pos, frc, source


def _spans(rec, t: np.ndarray, p_vsf: np.ndarray, f_ax: np.ndarray, fnorm: np.ndarray,
           prm: EstimatorParams):
    """Segments between the discontinuities, the impact bounces merged.

    Returns ``(spans, discontinuities, merged)``: ``(first, last)`` sample pairs,
    the discontinuities that bound them and those merged into a contact.
    """
    n = len(t)
    events = list(rec.discontinuities)
    if prm.detector == "model":
        # the model test knows no contact state: add where the force left / regained
        # its no-contact level, so that a release is a boundary whatever the test says
        # (unless the model test already placed a boundary there, within 0.1 s)
        near = max(1, int(round(0.1 / prm.sample_time)))
        model_onsets = np.array([d.onset_index for d in events], dtype=np.int64)
        events += [d for d in force_boundaries(t, fnorm, prm)
                   if not np.any(np.abs(model_onsets - d.onset_index) <= near)]
        events.sort(key=lambda d: d.onset_index)
    bounds = sorted({d.onset_index for d in events if 0 <= d.onset_index < n - 1})
    starts = [0] + [b + 1 for b in bounds]
    ends = bounds + [n - 1]
    spans = [(a, b) for a, b in zip(starts, ends, strict=True) if b >= a]
    spans, merged = _merge_within_contact(spans, p_vsf, f_ax, fnorm, prm)
    kept_onsets = {a - 1 for a, _ in spans}
    discontinuities = tuple(sorted(
        {(d.onset_index, d.kind): d for d in events if d.onset_index in kept_onsets}.values(),
        key=lambda d: d.onset_index))
    merged_out = tuple(sorted(
        {(d.onset_index, d.kind): d for d in events if d.onset_index in merged}.values(),
        key=lambda d: d.onset_index))
    return spans, discontinuities, merged_out


def identify(
    log: Any,
    params: EstimatorParams | None = None,
    k_f: float = D.K_F,
    k_p: float = D.K_P,
    decimation: int = 1,
    friction: bool = False,
    contact_models: bool = False,
    velocity: str = "tustin",
) -> Identification:
    """Identify the contact impedance of a demonstration.

    Parameters
    ----------
    log : DemonstrationLog
        Anything with ``t`` (n,), ``position`` (n, 3), ``force`` (n, 3) and
        optionally ``source``; uniformly sampled.  The estimator runs at the
        log's own sample interval (``params.sample_time`` is replaced by it).
    params : EstimatorParams
        Estimator settings (default: the thesis's experiments).
    k_f, k_p : float
        Controller stiffness along / across the contact normal for
        ``K_x`` (F.3), N/m.
    decimation : int
        Keep every ``decimation``-th recursive output.
    friction : bool
        Also fit Coulomb + viscous friction along the surface and the normal
        impedance with it removed, per contact segment, into
        ``quality["friction"]`` (:func:`impedance_pbd.perception.friction_aware_fit`;
        opt-in beyond the thesis, the linear estimates are unchanged).
    contact_models : bool
        Also fit Kelvin-Voigt and Hunt-Crossley along the normal by nonlinear
        least squares, per contact segment, with the BIC choice, into
        ``quality["contact_model"]`` (:func:`impedance_pbd.perception.fit_contact_models`).
    velocity : {"tustin", "kalman"}
        ``"kalman"`` also fits every contact segment on Kalman-smoothed
        velocity and acceleration (constant-jerk model, noise from the data)
        into ``quality["kalman"]`` (:func:`impedance_pbd.perception.kalman_batch`);
        the thesis's Tustin estimates stay the segment's result.

    Returns
    -------
    Identification
        With a ``warnings`` list: every result the data cannot support
        (see :func:`_plausibility`) is named there, never returned silently.
    """
    if velocity not in ("tustin", "kalman"):
        raise InputError(f"velocity: expected 'tustin' or 'kalman', got {velocity!r}")
    prm, t, pos, frc, source = _checked_inputs(log, params, k_f, k_p)
    n = len(t)
    est = RecursiveEstimator(prm)
    try:
        rec = est.run(t, pos, frc, decimation=decimation)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    ax = list(prm.axes)
    f_ax = frc[:, ax]
    p_vsf = pos[:, ax] + virtual_soft_finger(f_ax, prm.K_v, prm.B_v, prm.sample_time)
    fnorm = np.linalg.norm(f_ax, axis=1)

    spans, discontinuities, merged_out = _spans(rec, t, p_vsf, f_ax, fnorm, prm)
    segments: list[Segment] = []
    warnings: list[str] = []
    cache: dict = {}  # what the opt-in extras share across segments
    for s0, s1 in spans:
        seg, warn = _segment(len(segments), s0, s1, t, pos, p_vsf, f_ax, fnorm, prm, k_f, k_p)
        if ((friction or contact_models or velocity == "kalman") and seg.in_contact
                and seg.quality is not None):
            from dataclasses import replace

            from impedance_pbd.perception._beyond import segment_extras

            extra = segment_extras(seg, pos, frc, prm, friction=friction,
                                   contact_models=contact_models,
                                   kalman=velocity == "kalman", cache=cache)
            seg = replace(seg, quality={**seg.quality, **extra})
        segments.append(seg)
        warnings += warn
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
        discontinuities=discontinuities,
        segments=tuple(segments),
        time=t,
        force=f_ax,
        warnings=tuple(warnings),
        merged_discontinuities=merged_out,
    )


def no_contact_level(fnorm: np.ndarray, prm: EstimatorParams) -> float:
    """No-contact level of the force norm, N (the threshold detector's rule, offline).

    ``params.noise_floor`` when set, else mean + ``noise_floor_sigmas``
    standard deviations of the samples below half the threshold; never below
    ``noise_floor_fraction * force_threshold`` nor above the threshold.

    Parameters
    ----------
    fnorm : array, shape (n,)
        Norm of the identified force components, N.
    prm : EstimatorParams

    Returns
    -------
    float
        N.
    """
    thr = prm.force_threshold
    if prm.noise_floor is not None:
        level = prm.noise_floor
    else:
        quiet = fnorm[fnorm <= 0.5 * thr]
        level = (float(np.mean(quiet) + prm.noise_floor_sigmas * np.std(quiet))
                 if quiet.size else 0.0)
    return min(max(level, prm.noise_floor_fraction * thr), thr)


def force_boundaries(t: np.ndarray, fnorm: np.ndarray, prm: EstimatorParams
                     ) -> list[Discontinuity]:
    """Contact gained / lost where the force norm left / regained its no-contact level.

    A contact is a run of samples above ``force_threshold``, extended back to
    the last sample at the no-contact level (:func:`no_contact_level`) before
    it and forward to the last sample above that level after it; runs that
    touch after extension are one contact.

    Parameters
    ----------
    t : array, shape (n,)
        s.
    fnorm : array, shape (n,)
        Norm of the identified force components, N.
    prm : EstimatorParams

    Returns
    -------
    list of Discontinuity
        ``contact`` and ``release`` events (onset = last sample of the old
        condition; detection = the first sample that decided it).
    """
    n = fnorm.size
    level = no_contact_level(fnorm, prm)
    above = fnorm > prm.force_threshold
    quiet = np.flatnonzero(fnorm <= level)
    out: list[Discontinuity] = []
    k = 0
    while k < n:
        hits = np.flatnonzero(above[k:])
        if not hits.size:
            break
        i = k + int(hits[0])
        j = np.searchsorted(quiet, i) - 1
        onset = int(quiet[j]) if j >= 0 else -1
        nxt = np.searchsorted(quiet, i)
        end = int(quiet[nxt]) if nxt < quiet.size else n
        if onset >= 0 and (not out or onset > out[-1].onset_index):
            out.append(Discontinuity(onset, i, float(t[onset]), float(t[i]), "contact"))
        if end < n:
            out.append(Discontinuity(end - 1, end, float(t[end - 1]), float(t[end]),
                                     "release"))
        k = end + 1
    return out


def _merge_within_contact(
    spans: list[tuple[int, int]], p_vsf: np.ndarray, f_ax: np.ndarray, fnorm: np.ndarray,
    prm: EstimatorParams,
) -> tuple[list[tuple[int, int]], set[int]]:
    """Merge neighbouring contact spans that one linear contact model explains.

    A model-mismatch boundary inside one physical contact (the force never
    returned to the threshold between the two spans) is kept only when it
    marks a change of environment: when one batch model over both spans
    leaves a residual larger than ``1.5`` times the pooled residual of the
    two separate fits *and* larger than 2 % of the RMS contact force, *and*
    the two sides see different surfaces (normals more than 5 deg apart, or
    surface offsets more than 2 mm apart, or stiffness along the normal
    differing by more than 10 % where both excite it).  A change of
    excitation alone (a slow hold, sliding at constant depth, stick to slip)
    is merged.

    Returns
    -------
    spans : list of (int, int)
        The merged spans (inclusive).
    merged : set of int
        Onset indices of the boundaries that were removed.
    """
    out: list[tuple[int, int]] = []
    removed: set[int] = set()
    for span in spans:
        if out and _same_contact(out[-1], span, p_vsf, f_ax, fnorm, prm):
            removed.add(span[0] - 1)
            out[-1] = (out[-1][0], span[1])
        else:
            out.append(span)
    return out, removed


def _fit_rms(p_vsf, f_ax, prm, a, b) -> tuple[float, int] | None:
    if b + 1 - (a + 2) < 2 * prm.n_regressors:
        return None
    fit = batch_from_vsf(p_vsf, f_ax, prm.sample_time, prm.A, a, b + 1, prm.rcond,
                         prm.residual_floor)
    return float(np.sqrt(np.sum(fit.residual_rms**2))), fit.n_rows


def _same_contact(left, right, p_vsf, f_ax, fnorm, prm) -> bool:
    thr = prm.force_threshold
    a0, a1 = left
    b0, b1 = right
    if not (np.median(fnorm[a0:a1 + 1]) > thr or np.median(fnorm[b0:b1 + 1]) > thr):
        return False
    # one physical contact: no sample at or below the threshold around the boundary
    lo, hi = max(a0, a1 - 5), min(b1, b0 + 5)
    if np.any(fnorm[lo:hi + 1] <= thr):
        return False
    fa, fb = _fit_rms(p_vsf, f_ax, prm, a0, a1), _fit_rms(p_vsf, f_ax, prm, b0, b1)
    fm = _fit_rms(p_vsf, f_ax, prm, a0, b1)
    if fm is None:
        return True
    parts = [x for x in (fa, fb) if x is not None]
    pooled = (math.sqrt(sum(r * r * m for r, m in parts) / sum(m for _, m in parts))
              if parts else 0.0)
    # Tustin outputs are sums of three samples (3.14): 4x the force
    f_rms = 4.0 * float(np.sqrt(np.mean(fnorm[a0:b1 + 1] ** 2)))
    if fm[0] <= max(1.5 * pooled, 0.02 * f_rms):
        return True
    # the linear model cannot absorb the change (stick-slip friction, say): still one
    # environment if both sides see the same surface -- normal, location and (where
    # both excite it) stiffness along it
    ga, gb = _geometry(p_vsf, f_ax, prm, a0, a1), _geometry(p_vsf, f_ax, prm, b0, b1)
    if ga is None or gb is None:
        return False
    (na, oa, ka), (nb, ob, kb) = ga, gb
    if float(na @ nb) < math.cos(math.radians(5.0)) or abs(oa - ob) > 2e-3:
        return False
    return ka is None or kb is None or abs(ka - kb) <= 0.1 * max(abs(ka), abs(kb))


def _geometry(p_vsf, f_ax, prm, a, b) -> tuple[np.ndarray, float, float | None] | None:
    """Normal (identified axes), surface offset (m) and k_app (N/m, or None) of a span."""
    if b + 1 - (a + 2) < 2 * prm.n_regressors:
        return None
    fit = batch_from_vsf(p_vsf, f_ax, prm.sample_time, prm.A, a, b + 1, prm.rcond,
                         prm.residual_floor)
    sl = slice(a, b + 1)
    exc = excitation(p_vsf[sl], prm.sample_time)
    mean_f = f_ax[sl].mean(axis=0)
    n_d, _, excited, _ = _choose_normal(fit.K, exc, mean_f)
    ref = p_vsf[sl].mean(axis=0)
    if not excited:
        return n_d, float(ref @ n_d), None
    _, off = surface_point(fit.c, fit.K, n_d, ref)
    proj = exc.basis @ (exc.basis.T @ n_d)
    return n_d, off, float(proj @ fit.K @ n_d) / float(proj @ proj)


def _force_direction(mean_f: np.ndarray) -> np.ndarray | None:
    """Unit vector against the mean applied force (the outward normal of a frictionless
    contact), or None for a zero mean force."""
    nf = float(np.linalg.norm(mean_f))
    return -mean_f / nf if nf > 0 else None


def _choose_normal(K: np.ndarray, exc, mean_f: np.ndarray
                   ) -> tuple[np.ndarray, bool, bool, float]:
    """The contact normal a segment's data support (identified axes).

    Returns ``(normal, stuck, normal_excited, along)``: the outward unit normal;
    whether the stiffest direction was a tangential one held by static
    friction; whether the motion excited the normal (at least half of it in
    the excited subspace); and that fraction.
    """
    n_force = _force_direction(mean_f)
    _, _, U = contact_normal(K)
    E = exc.basis
    d = K.shape[0]
    if E.shape[1] == d:
        cands = U.T  # (F.2): every direction excited; u_1 first
    elif E.shape[1] > 0:
        # only the excited rows of K carry information: the normal is the force
        # response to the excited motion (right singular vectors of E E^T K)
        _, _, vt = np.linalg.svd(E @ E.T @ K)
        cands = vt[: E.shape[1]]
    else:
        cands = np.array([n_force if n_force is not None else U[:, 0]])
    n_d = cands[0]
    cone = math.cos(math.atan(D.FRICTION_CONE_MU))
    stuck = False
    if n_force is not None and abs(float(n_d @ n_force)) < cone and len(cands) > 1:
        # the stiffest direction lies outside any friction cone around the contact force:
        # a tangential direction held by static friction (the tip stuck, so the finger
        # alone sets its stiffness, K = K_v).  The unilateral normal is the stiff
        # direction along the force.
        best = max(cands[1:], key=lambda u: abs(float(u @ n_force)))
        if abs(float(best @ n_force)) >= cone:
            n_d, stuck = best, True
    n_d = orient_normal(n_d, mean_f)
    along = exc.along(n_d)
    normal_excited = along >= 0.5  # at least 30 deg of the motion's reach
    if not normal_excited and n_force is not None:
        # sliding at constant depth or a static hold: the stiffness along the normal
        # is not in the data; the normal is the contact force's direction
        n_d = orient_normal(n_force, mean_f)
        along = exc.along(n_d)
    return n_d, stuck, normal_excited, along


def _directions(where: str, K: np.ndarray, exc, mean_f: np.ndarray, prm: EstimatorParams):
    """The contact normal of a segment's stiffness ``K`` (d, d) and its checks.

    Returns ``(n_d, singular_values, normal_excited, stats, warnings)``: the unit
    normal over the identified axes, the singular values of ``K`` (N/m), whether
    the motion excites the normal, the excitation figures and the warnings
    (stuck tip, unexcited directions, normal outside the friction cone).
    """
    warnings: list[str] = []
    n_force = _force_direction(mean_f)
    d = prm.n_axes
    _, sv, _ = contact_normal(K)
    n_d, stuck, normal_excited, along = _choose_normal(K, exc, mean_f)
    if stuck:
        warnings.append(f"{where}: the stiffest direction ({sv[0]:.4g} N/m) is tangential, "
                        "held by static friction (the tip was stuck); the normal is the stiff "
                        "direction along the contact force")
    unexcited = [embed_axes(exc.directions[:, j], prm.axes, 0.0)
                 for j in range(d) if not exc.excited[j]]
    if unexcited:
        warnings.append(
            f"{where}: {len(unexcited)} direction(s) not excited by the motion "
            f"({', '.join(_fmt_vec(u) for u in unexcited)}); their stiffness is not identified "
            "and was not used for the normal")
    force_angle = (math.degrees(math.acos(min(1.0, abs(float(n_d @ n_force)))))
                   if n_force is not None else None)
    if force_angle is not None and force_angle > math.degrees(math.atan(D.FRICTION_CONE_MU)):
        warnings.append(
            f"{where}: the identified normal is {force_angle:.1f} deg from the mean contact "
            f"force, more than a friction cone of mu = {D.FRICTION_CONE_MU:g} explains")
    stats = {"excitation": {"directions": [embed_axes(exc.directions[:, j], prm.axes, 0.0)
                                           for j in range(d)],
                            "amplitude": exc.amplitude, "noise": exc.noise,
                            "excited": exc.excited},
             "unexcited_directions": unexcited, "normal_excitation": along,
             "normal_force_angle_deg": force_angle, "force_normal": (
                 embed_axes(n_force, prm.axes, 0.0) if n_force is not None else None)}
    return n_d, sv, normal_excited, stats, warnings


def _normal_fit(where: str, batch, E: np.ndarray, n_d: np.ndarray, normal3: np.ndarray,
                ref: np.ndarray, s0: int, s1: int, t: np.ndarray, pos: np.ndarray,
                p_vsf: np.ndarray, f_ax: np.ndarray, fnorm: np.ndarray, prm: EstimatorParams):
    """Stiffness and surface along an excited normal, with their intervals (docs/theory.md §2.4).

    Returns ``(k_app, sigma_app, k_E, sigma_E, k_E_interval, point3, offset, stats,
    warnings)``: N/m, the surface point (3,) in m and its offset along ``normal3``.
    """
    sl = slice(s0, s1 + 1)
    K = batch.K
    d = prm.n_axes
    warnings: list[str] = []
    proj = E @ (E.T @ n_d)
    wK = proj / float(proj @ proj)  # k_app = n^T E E^T K n / |E^T n|^2
    k_app = float(wK @ K @ n_d)
    sig_app = normal_stiffness_uncertainty(n_d, batch.S, batch.R_inv, prm.A)
    pt_d, _ = surface_point(batch.c, K, n_d, ref)
    z = z_value()
    nr = prm.n_regressors
    w_k = np.zeros(nr)
    w_k[1 : 1 + d] = wK
    se_k = linear_stderr(p_vsf, f_ax, s0, s1 + 1, prm.sample_time, batch.theta_I,
                         batch.R_inv, w_k, n_d)
    w_s = np.zeros(nr)
    w_s[0] = -1.0 / k_app if k_app != 0 else 0.0
    w_s[1 : 1 + d] = -pt_d / k_app if k_app != 0 else 0.0
    se_s = linear_stderr(p_vsf, f_ax, s0, s1 + 1, prm.sample_time, batch.theta_I,
                         batch.R_inv, w_s, n_d)
    # numerical resolution: the smallest step of the data along the normal
    res = _resolution(pos[sl][:, prm.axes] @ n_d, f_ax[sl] @ n_d)
    amp = max(float(np.std((p_vsf[sl] - ref) @ n_d)), 1e-300)
    se_k = max(se_k, abs(k_app) * (res[0] + res[1] / prm.K_v) / amp)
    se_s = max(se_s, res[0])
    # noise in the regressors (errors in variables) biases the fit; its size is
    # measured by refitting the segment at a quarter of the bandwidth
    bias_k, bias_s = _bandwidth_bias(p_vsf, f_ax, s0, s1, prm, n_d, wK, k_app,
                                     float(n_d @ pt_d), ref)
    depth = abs(float((ref - pt_d) @ n_d))
    half_k = z * se_k + bias_k
    half_s = z * se_s + bias_s + depth * half_k / max(abs(k_app), 1e-300)
    k_iv = (k_app - half_k, k_app + half_k)
    k_E, sig_E, interval = environment_stiffness(k_app, half_k, prm.K_v)
    point3 = embed_axes(pt_d, prm.axes, pos[sl].mean(axis=0))
    off = float(normal3 @ point3)
    stats = {"apparent_stiffness_stderr": se_k, "apparent_stiffness_bias": bias_k,
             "apparent_stiffness_interval": k_iv, "surface_offset_stderr": se_s,
             "surface_offset_bias": bias_s,
             "surface_offset_interval": (off - half_s, off + half_s),
             "confidence": D.CONFIDENCE}
    warnings += _plausibility(where, k_app, k_iv, float(n_d @ batch.B @ n_d),
                              float(z * np.sqrt(n_d**2 @ batch.sigma_B**2 @ n_d**2)),
                              prm.K_v, batch.residual_rms, fnorm[sl])
    return k_app, sig_app, k_E, sig_E, interval, point3, off, stats, warnings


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
) -> tuple[Segment, list[str]]:
    med = float(np.median(fnorm[s0 : s1 + 1]))
    in_contact = med > prm.force_threshold
    batch = None
    if s1 + 1 - (s0 + 2) >= prm.n_regressors:
        batch = batch_from_vsf(p_vsf, f_ax, prm.sample_time, prm.A, s0, s1 + 1, prm.rcond,
                               prm.residual_floor)
    base = Segment(index, s0, s1, float(t[s0]), float(t[s1]), bool(in_contact), med, batch)
    if not in_contact or batch is None:
        return base, []
    sl = slice(s0, s1 + 1)
    where = f"contact {t[s0]:.3f}-{t[s1]:.3f} s"
    exc = excitation(p_vsf[sl], prm.sample_time)
    n_d, sv, normal_excited, stats, warnings = _directions(where, batch.K, exc,
                                                           f_ax[sl].mean(axis=0), prm)
    normal3 = embed_axes(n_d, prm.axes, 0.0)
    ref = p_vsf[sl].mean(axis=0)
    k_app: float | None
    sig_app: float | None
    k_E: float | None
    sig_E: float | None
    if normal_excited:
        k_app, sig_app, k_E, sig_E, interval, point3, off, more, warn = _normal_fit(
            where, batch, exc.basis, n_d, normal3, ref, s0, s1, t, pos, p_vsf, f_ax, fnorm, prm)
        stats.update(more)
        warnings += warn
    else:
        k_app = sig_app = k_E = sig_E = None
        interval = None
        point3 = embed_axes(ref - (ref @ n_d) * n_d + (pos[sl][:, prm.axes] @ n_d).mean() * n_d,
                            prm.axes, pos[sl].mean(axis=0))
        off = float(normal3 @ point3)
        warnings.append(f"{where}: the motion did not excite the normal direction "
                        f"({_fmt_vec(normal3)}); no stiffness along it is reported and the "
                        "surface is the mean contact position")
    warnings += _sign_check(where, t, pos, s0, normal3, fnorm, prm.force_threshold)
    if t[s1] - t[s0] < D.MIN_CONTACT:
        # a bounce or a touch: too short for any of the checks above to mean much
        warnings = [f"{where}: a contact of {1e3 * (t[s1] - t[s0]):.0f} ms (a bounce or a "
                    f"touch, shorter than {D.MIN_CONTACT:g} s): its estimates are not reliable"]
    seg = Segment(
        index, s0, s1, float(t[s0]), float(t[s1]), True, med, batch,
        normal=normal3,
        singular_values=sv,
        surface_point=point3,
        surface_offset=off,
        apparent_stiffness=k_app,
        apparent_stiffness_uncertainty=sig_app,
        environment_stiffness=k_E,
        environment_stiffness_uncertainty=sig_E,
        environment_stiffness_interval=interval,
        stiffness_design=stiffness_design(normal3, k_f, k_p),
        quality=stats,
        warnings=tuple(warnings),
    )
    return seg, warnings


def _bandwidth_bias(p_vsf, f_ax, s0, s1, prm, n_d, wK, k_app, offset, ref
                    ) -> tuple[float, float]:
    """Size of the errors-in-variables bias of ``k_app`` (N/m) and the surface (m).

    Force noise enters the regressors through the finger (``p = x + f/K_v``)
    and, amplified, through their differences (velocity, acceleration), so
    least squares is biased by an amount that grows with the noise bandwidth.
    The segment is refitted after a further zero-phase low-pass at a quarter
    of the remaining bandwidth (the same linear filter on position and force
    leaves the linear model unchanged); the change of the estimate is the
    size of the bias, added to the interval's half-width.
    """
    from impedance_pbd.signals import butter_lowpass

    fs = 1.0 / prm.sample_time
    cut = min(10.0, 0.05 * fs)
    pad = int(round(0.5 / cut * fs))
    a, b = max(0, s0 - pad), min(len(p_vsf), s1 + 1 + pad)
    if b - a < 4 * pad or s1 + 1 - (s0 + 2) < 2 * prm.n_regressors:
        return 0.0, 0.0
    p2 = butter_lowpass(p_vsf[a:b], cut, fs, order=2, zero_phase=True)
    f2 = butter_lowpass(f_ax[a:b], cut, fs, order=2, zero_phase=True)
    fit = batch_from_vsf(p2, f2, prm.sample_time, prm.A, s0 - a, s1 + 1 - a, prm.rcond,
                         prm.residual_floor)
    k2 = float(wK @ fit.K @ n_d)
    if not (math.isfinite(k2) and k2 != 0.0):
        return 0.0, 0.0
    pt2, off2 = surface_point(fit.c, fit.K, n_d, ref)
    return abs(k2 - k_app), (abs(off2 - offset) if math.isfinite(off2) else 0.0)


def _fmt_vec(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x + 0.0:.2f}" for x in np.round(np.asarray(v, float), 2)) + "]"


def _resolution(x: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    """Smallest non-zero step of a position (m) and a force (N) series, or their ulp."""
    out = []
    for v in (x, f):
        dv = np.abs(np.diff(v))
        dv = dv[dv > 0]
        scale = float(np.max(np.abs(v))) if v.size else 0.0
        ulp = float(np.spacing(scale)) if scale > 0 else 0.0
        out.append(max(float(np.min(dv)) if dv.size else 0.0, ulp))
    return out[0], out[1]


def _plausibility(where: str, k_app: float, k_iv: tuple[float, float], b_n: float,
                  sig_b: float, K_v: float, residual_rms: np.ndarray,
                  force_norm: np.ndarray) -> list[str]:
    """Warnings for an apparent stiffness a passive surface cannot have."""
    out: list[str] = []
    fix = ("the force column may be the reaction on the robot (negate it: --force-sign -1), "
           "in the wrong unit, or the finger parameters (--kv) may not match the data")
    if k_app >= K_v:
        out.append(f"{where}: apparent stiffness {k_app:.4g} N/m is at or above the virtual "
                   f"finger's K_v = {K_v:g} N/m, impossible for a passive surface in series "
                   f"with the finger: {fix}")
    elif k_iv[1] < 0:
        out.append(f"{where}: negative stiffness along the normal ({k_app:.4g} N/m): {fix}")
    if b_n + sig_b < 0:
        out.append(f"{where}: negative damping along the normal ({b_n:.4g} N s/m)")
    # residuals of the Tustin outputs (3.14), sums of four force samples, against the force
    if float(np.max(residual_rms)) <= 1e-9 * 4.0 * float(np.sqrt(np.mean(force_norm**2))):
        out.append(f"{where}: the fit is exact to rounding (noise-free data); its interval "
                   "reflects only the numerical resolution of the log")
    return out


def _sign_check(where: str, t: np.ndarray, pos: np.ndarray, s0: int,
                normal3: np.ndarray, fnorm: np.ndarray, thr: float) -> list[str]:
    """Warn when the tip approached the contact moving *along* the outward normal.

    The identification force is the one applied to the environment, so the
    outward normal (oriented against it) must point against the approach: a
    tip that moved along it into contact means the force sign is inverted.
    """
    ts = float(t[1] - t[0])
    w = max(2, int(round(0.1 / ts)))
    a = s0 - w
    # only an approach from free motion tells (not the rebound between impact bounces)
    if a < 0 or np.any(fnorm[a:s0] > thr):
        return []
    seg = pos[a : s0 + 1] @ normal3
    v = (seg[-1] - seg[0]) / (t[s0] - t[a])
    speed = float(np.linalg.norm(pos[s0] - pos[a]) / (t[s0] - t[a]))
    if v > 0.5 * speed and v > 5e-3:
        return [f"{where}: the tip approached the surface moving along its outward normal "
                f"({v * 1e3:.3g} mm/s): the force sign convention looks inverted (the log "
                "holds the reaction on the robot); negate it with --force-sign -1"]
    return []
