"""Opt-in identification beyond the thesis (its section 7.2, issue 14), per contact segment.

:func:`segment_extras` is what :func:`impedance_pbd.perception.identify`
calls for every contact segment when one of its opt-ins is set; the results
go into the segment's ``quality`` dict (so into ``identification.json``), and
never change the thesis's estimates beside them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd.perception._design import embed_axes, environment_stiffness, surface_point
from impedance_pbd.perception._friction import friction_aware_fit, friction_recursive
from impedance_pbd.perception._kalman import kalman_batch, kalman_states
from impedance_pbd.perception._nonlinear import fit_contact_models
from impedance_pbd.perception._params import EstimatorParams

__all__ = ["segment_extras", "friction_quality", "contact_model_quality", "kalman_quality"]


def friction_quality(seg: Any, pos: np.ndarray, force: np.ndarray,
                     prm: EstimatorParams) -> dict[str, Any]:
    """``quality["friction"]`` of one contact segment (see README, "Friction").

    Parameters
    ----------
    seg : Segment
        A contact segment of the linear identification (its normal starts the fit).
    pos, force : array, shape (n, 3)
        Real tip position (m) and force applied to the environment (N), base
        frame, whole log (friction acts in the whole tangent plane).
    prm : EstimatorParams

    Returns
    -------
    dict
        ``mu``, ``mu_stderr``, ``mu_interval``, ``b_t`` (N s/m) with the same,
        ``n_sliding``, ``speed_range`` (m/s), ``v_eps`` (m/s), ``residual_rms``
        (N), ``mu_recursive_end`` (the recursive estimate at the segment's
        end) and the normal impedance with the friction removed: ``normal``,
        ``normal_change_deg`` (from the linear fit's), ``apparent_stiffness``,
        ``environment_stiffness`` (N/m), ``surface_point`` (m),
        ``surface_offset`` (m); ``None`` values when the segment never slides.
    """
    s0, s1 = seg.start_index, seg.end_index
    ax = list(prm.axes)
    n_lin = np.asarray(seg.normal, dtype=float)[ax]
    if s1 + 1 - (s0 + 2) < 4 * prm.n_regressors or seg.end_time - seg.start_time < D.MIN_CONTACT:
        return {"mu": None, "b_t": None,
                "note": f"a contact shorter than {D.MIN_CONTACT:g} s: no friction fit"}
    fit = friction_aware_fit(pos, force, n_lin, s0, s1 + 1, prm.sample_time, prm.K_v,
                             prm.B_v, axes=prm.axes)
    pos_ax = pos[:, ax]
    n_d = fit.normal
    k_app = float(n_d @ fit.K @ n_d)
    k_E, _, _ = environment_stiffness(k_app, 0.0, prm.K_v)
    ref = pos_ax[s0 : s1 + 1].mean(axis=0)
    pt_d, _ = surface_point(fit.c, fit.K, n_d, ref)
    point3 = embed_axes(pt_d, prm.axes, np.asarray(seg.surface_point, dtype=float))
    normal3 = embed_axes(n_d, prm.axes, 0.0)
    out: dict[str, Any] = {
        "normal": normal3,
        "normal_change_deg": math.degrees(math.acos(min(1.0, abs(float(n_d @ n_lin))))),
        "apparent_stiffness": k_app,
        "environment_stiffness": k_E,
        "surface_point": point3,
        "surface_offset": float(normal3 @ point3),
    }
    fr = fit.friction
    if fr is None:
        out.update({"mu": None, "b_t": None, "note": "the segment does not slide: no friction"})
        return out
    out.update(fr.to_dict())
    track = friction_recursive(pos[s0 : s1 + 1], force[s0 : s1 + 1], normal3,
                               prm.sample_time, v_eps=fr.v_eps)
    ok = np.flatnonzero(np.isfinite(track.mu))
    out["mu_recursive_end"] = float(track.mu[ok[-1]]) if ok.size else None
    return out


def contact_model_quality(seg: Any, pos: np.ndarray, force: np.ndarray,
                          prm: EstimatorParams) -> dict[str, Any]:
    """``quality["contact_model"]``: Kelvin-Voigt vs Hunt-Crossley along the normal.

    Fitted on the real tip position and the force over the identified axes
    (the normal's tilt is fitted only where the data move), started from the
    linear fit's normal and surface.  Keys ``kelvin_voigt`` and
    ``hunt_crossley`` (:meth:`ContactModelFit.to_dict`: ``k``, ``exponent``,
    ``damping``, ``surface_offset``, their ``_stderr``, ``rss``, ``aic``,
    ``bic``, ``normal``), ``preferred`` and ``delta_bic``.
    """
    if seg.end_time - seg.start_time < D.MIN_CONTACT or seg.surface_offset is None:
        return {"preferred": None,
                "note": f"a contact shorter than {D.MIN_CONTACT:g} s or without a surface"}
    ax = list(prm.axes)
    r = fit_contact_models(pos[:, ax], force[:, ax], np.asarray(seg.normal, float)[ax],
                           float(seg.surface_offset), prm.sample_time, seg.start_index,
                           seg.end_index + 1)
    out: dict[str, Any] = {"preferred": r["preferred"], "delta_bic": r["delta_bic"]}
    for key in ("kelvin_voigt", "hunt_crossley"):
        d = r[key].to_dict()
        d["normal"] = embed_axes(d["normal"], prm.axes, 0.0)
        out[key] = d
    return out


def kalman_quality(seg: Any, pos: np.ndarray, force: np.ndarray, prm: EstimatorParams,
                   cache: dict | None = None) -> dict[str, Any]:
    """``quality["kalman"]``: the local model on Kalman-smoothed velocity and acceleration.

    Keys ``c``, ``K``, ``B``, ``M`` (``Theta_I`` layout over the identified
    axes) and ``sigma_K``, ``sigma_B``, ``sigma_M`` (white-residual standard
    errors), ``apparent_stiffness``, ``damping_normal``, ``inertia_normal``
    (``n^T K n``, ``n^T B n``, ``n^T M n`` along the segment's normal),
    ``ratio`` (``q / r``), ``order`` and ``measurement_noise`` (m, per axis).
    """
    ax = list(prm.axes)
    cache = {} if cache is None else cache
    if "kalman_states" not in cache:
        cache["kalman_states"] = kalman_states(pos[:, ax], prm.sample_time, 4)
    ks = cache["kalman_states"]
    kb = kalman_batch(pos[:, ax], force[:, ax], prm.K_v, prm.B_v, prm.sample_time,
                      seg.start_index, seg.end_index + 1, states=ks)
    n = np.asarray(seg.normal, dtype=float)[ax]
    return {"c": kb.c, "K": kb.K, "B": kb.B, "M": kb.M, "sigma_K": kb.sigma_K,
            "sigma_B": kb.sigma_B, "sigma_M": kb.sigma_M,
            "apparent_stiffness": float(n @ kb.K @ n), "damping_normal": float(n @ kb.B @ n),
            "inertia_normal": float(n @ kb.M @ n), "ratio": kb.ratio, "order": kb.order,
            "measurement_noise": np.sqrt(ks.r), "residual_rms": kb.residual_rms}


def segment_extras(seg: Any, pos: np.ndarray, force: np.ndarray, prm: EstimatorParams, *,
                   friction: bool = False, contact_models: bool = False,
                   kalman: bool = False, cache: dict | None = None) -> dict[str, Any]:
    """The opt-in results of one contact segment, keyed for its ``quality`` dict.

    ``pos``, ``force``: shape (n, 3), m and N, base frame, the whole log;
    ``cache``: shared by the segments of one log (the smoothed states).
    """
    out: dict[str, Any] = {}
    if friction:
        out["friction"] = friction_quality(seg, pos, force, prm)
    if contact_models:
        out["contact_model"] = contact_model_quality(seg, pos, force, prm)
    if kalman:
        out["kalman"] = kalman_quality(seg, pos, force, prm, cache)
    return out
