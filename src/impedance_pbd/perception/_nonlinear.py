"""Nonlinear (Hunt-Crossley) contact identification (beyond the thesis: its 7.2, issue 14).

Along the identified contact normal ``n`` the penetration of the real tip is
``delta = s - n . x`` (``s`` the surface offset, m) and the normal force it
applies ``f_n = -n . f`` (N).  Two models are fitted to the same samples by
nonlinear least squares (:func:`scipy.optimize.least_squares`, the surface
offset of the linear fit as the start, ``s`` free):

    Kelvin-Voigt (1.1)   f_n = k delta + b delta'                  (k, b, s)
    Hunt-Crossley (1.2)  f_n = k delta^e + lam delta^e delta'       (k, e, lam, s)

(both zero where ``delta <= 0``), with standard errors from the Jacobian
inflated by the residuals' autocorrelation (the samples are not
independent), and an information criterion (BIC, also AIC) for the choice:
the model with the smaller BIC is the one the data prefer.

Units: m, N, s; ``k`` in N/m^e, ``lam`` in N s/m^(e+1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from impedance_pbd.defaults import POSITION_FILTER_HZ
from impedance_pbd.errors import InputError

#: zero-phase low-pass of the position before differentiating, Hz
CUTOFF = 20.0

__all__ = ["ContactModelFit", "fit_contact_models", "fit_kelvin_voigt", "fit_hunt_crossley",
           "normal_penetration"]


@dataclass(frozen=True)
class ContactModelFit:
    """One contact model fitted along the normal.

    Attributes
    ----------
    model : {"kelvin-voigt", "hunt-crossley"}
    params : dict of str to float
        ``k`` (N/m^e), ``exponent`` (1 for Kelvin-Voigt), ``damping`` (``b``,
        N s/m, or ``lam``, N s/m^(e+1)), ``surface_offset`` (m).
    stderr : dict of str to float
        Standard errors of the same (autocorrelation-inflated).
    n_samples : int
    rss : float
        Residual sum of squares, N^2.
    residual_rms : float
        N.
    aic, bic : float
        ``N ln(RSS/N) + 2 p`` and ``N ln(RSS/N) + p ln N``.
    residuals : ndarray, shape (n_samples,)
        Measured minus model normal force, N (not in :meth:`to_dict`).
    normal : ndarray, shape (D,)
        The fitted outward normal.
    """

    model: str
    params: dict[str, float]
    stderr: dict[str, float]
    n_samples: int
    rss: float
    residual_rms: float
    aic: float
    bic: float
    residuals: np.ndarray = field(repr=False, compare=False, default_factory=lambda: np.empty(0))
    normal: np.ndarray = field(repr=False, compare=False, default_factory=lambda: np.empty(0))

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model, **self.params,
                **{f"{k}_stderr": v for k, v in self.stderr.items()},
                "n_samples": self.n_samples, "rss": self.rss,
                "residual_rms": self.residual_rms, "aic": self.aic, "bic": self.bic,
                "normal": self.normal}


def normal_penetration(position: np.ndarray, force: np.ndarray, normal: np.ndarray,
                       sample_time: float, cutoff: float = POSITION_FILTER_HZ
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position along the normal, its rate, and the normal force.

    Parameters
    ----------
    position, force : array, shape (n, D)
        Real tip position (m), force applied to the environment (N).
    normal : array, shape (D,)
        Outward unit normal.
    sample_time : float
        s.
    cutoff : float
        Zero-phase low-pass before differentiating, Hz (0 = none).

    Returns
    -------
    x_n : ndarray, shape (n,)
        ``n . x``, m.
    xd_n : ndarray, shape (n,)
        Its rate, m/s.
    f_n : ndarray, shape (n,)
        ``-n . f`` (pressing > 0), N.
    """
    from impedance_pbd.perception._friction import tip_velocity

    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    x = np.asarray(position, dtype=float) @ n
    xd = tip_velocity(x[:, None], sample_time, cutoff)[:, 0]
    return x, xd, -(np.asarray(force, dtype=float) @ n)


def _inflation(res: np.ndarray) -> float:
    """Variance inflation of a mean-like estimate for autocorrelated residuals (>= 1)."""
    r = res - res.mean()
    m = r.size
    v = float(r @ r)
    if v <= 0 or m < 10:
        return 1.0
    lags = max(1, min(m // 4, int(4 * (m / 100.0) ** (2.0 / 9.0)) * 10))
    s = 1.0
    for lag in range(1, lags + 1):
        s += 2.0 * (1.0 - lag / (lags + 1.0)) * float(r[lag:] @ r[:-lag]) / v
    return max(1.0, s)


def _criteria(res: np.ndarray, p: int, floor: float) -> tuple[float, float, float]:
    m = res.size
    rss = max(float(res @ res), m * floor**2)
    ll = m * math.log(rss / m)
    return rss, ll + 2 * p, ll + p * math.log(m)


def _stderr(jac: np.ndarray, res: np.ndarray, p: int) -> np.ndarray:
    m = res.size
    s2 = float(res @ res) / max(m - p, 1)
    cov = np.linalg.pinv(jac.T @ jac) * s2 * _inflation(res)
    return np.sqrt(np.maximum(np.diag(cov), 0.0))


class _Normal:
    """Unit normal ``n(a) = (n0 + a T) / |.|`` over tangent coordinates ``a`` (d - 1,)."""

    def __init__(self, normal0: np.ndarray, free: bool = True):
        n0 = np.asarray(normal0, dtype=float)
        self.n0 = n0 / np.linalg.norm(n0)
        self.T = np.linalg.svd(self.n0[None, :])[2][1:] if free else np.zeros((0, n0.size))
        self.m = self.T.shape[0]

    def __call__(self, a: np.ndarray) -> np.ndarray:
        v = self.n0 + np.asarray(a) @ self.T
        return v / np.linalg.norm(v)


def _fit(kind: str, position, velocity, force, normal0, offset0, resolution, th0_list,
         free_normal: bool) -> ContactModelFit:
    """Least squares of one model over (its parameters, surface offset, normal tilt)."""
    pos = np.asarray(position, dtype=float)
    vel = np.asarray(velocity, dtype=float)
    frc = np.asarray(force, dtype=float)
    if pos.ndim == 1:
        pos, vel, frc = pos[:, None], vel[:, None], frc[:, None]
        normal0 = np.atleast_1d(normal0)
    nrm = _Normal(normal0, free_normal and pos.shape[1] > 1)
    scale = max(float(np.std(pos @ nrm.n0)), 1e-6)
    n_model = 2 if kind == "kelvin-voigt" else 3

    def model(th):
        n = nrm(th[n_model + 1 :])
        x = pos @ n
        xd = vel @ n
        d = offset0 + th[n_model] * scale - x
        inside = d > 0
        if kind == "kelvin-voigt":
            k, b = th[0], th[1]
            pred = np.where(inside, k * d - b * xd, 0.0)
        else:
            lk, e, a = th[0], th[1], th[2]
            de = np.where(inside, np.abs(d) ** e, 0.0)
            pred = math.exp(lk) * de * (1.0 - a * xd)
        return pred, -(frc @ n)

    def resid(th):
        pred, fn = model(th)
        return pred - fn

    if kind == "kelvin-voigt":
        lo = [-np.inf, -np.inf, -np.inf] + [-0.2] * nrm.m
        hi = [np.inf, np.inf, np.inf] + [0.2] * nrm.m
    else:
        lo = [-np.inf, 0.5, -np.inf, -np.inf] + [-0.2] * nrm.m
        hi = [np.inf, 4.0, np.inf, np.inf] + [0.2] * nrm.m
    best = None
    for th0 in th0_list:
        th0 = np.concatenate([th0, np.zeros(nrm.m)])
        sol = least_squares(resid, th0, method="trf", bounds=(lo, hi), x_scale="jac",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400)
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None  # both callers pass at least one start
    th = best.x
    pred, fn = model(th)
    res = fn - pred
    p = th.size
    se = _stderr(best.jac, res, p)
    rss, aic, bic = _criteria(res, p, resolution)
    n_fit = nrm(th[n_model + 1 :])
    off = float(offset0 + th[n_model] * scale)
    if kind == "kelvin-voigt":
        params = {"k": float(th[0]), "exponent": 1.0, "damping": float(th[1]),
                  "surface_offset": off}
        errs = {"k": float(se[0]), "exponent": 0.0, "damping": float(se[1]),
                "surface_offset": float(se[2] * scale)}
    else:
        k = math.exp(th[0])
        params = {"k": k, "exponent": float(th[1]), "damping": float(th[2] * k),
                  "surface_offset": off}
        errs = {"k": k * float(se[0]), "exponent": float(se[1]),
                "damping": float(math.hypot(k * se[2], th[2] * k * se[0])),
                "surface_offset": float(se[3] * scale)}
    return ContactModelFit(kind, params, errs, int(res.size), rss,
                           float(np.sqrt(np.mean(res**2))), aic, bic, res, n_fit)


def fit_kelvin_voigt(position: np.ndarray, velocity: np.ndarray, force: np.ndarray,
                     normal0: np.ndarray, offset0: float, resolution: float = 0.0,
                     free_normal: bool = True) -> ContactModelFit:
    """``f_n = k delta + b delta'`` (``delta = s - n . x > 0``, else 0) by least squares.

    The surface offset ``s`` and (with ``free_normal``) the normal's tilt
    are fitted too: a normal a tenth of a degree off turns centimetres of
    wiping into tenths of a millimetre of apparent penetration.

    Parameters
    ----------
    position, velocity, force : array, shape (m, D)
        Real tip position (m), its velocity (m/s), force applied to the
        environment (N) over the samples of one contact.
    normal0 : array, shape (D,)
        Starting outward unit normal.
    offset0 : float
        Start of the surface offset ``s = n . (surface point)``, m.
    resolution : float
        Force resolution, N: the RSS is floored at ``m resolution^2`` for the
        criteria (noise-free data).
    free_normal : bool

    Returns
    -------
    ContactModelFit
    """
    n0 = np.asarray(normal0, dtype=float) / np.linalg.norm(normal0)
    x, xd = np.asarray(position) @ n0, np.asarray(velocity) @ n0
    fn = -(np.asarray(force) @ n0)
    inside = offset0 - x > 0
    A = np.column_stack([offset0 - x, -xd])[inside]
    (k0, b0), *_ = np.linalg.lstsq(A, fn[inside], rcond=None)
    return _fit("kelvin-voigt", position, velocity, force, n0, offset0, resolution,
                [np.array([k0, b0, 0.0])], free_normal)


def fit_hunt_crossley(position: np.ndarray, velocity: np.ndarray, force: np.ndarray,
                      normal0: np.ndarray, offset0: float, resolution: float = 0.0,
                      free_normal: bool = True, exponents0: tuple[float, ...] = (1.0, 1.5, 2.0)
                      ) -> ContactModelFit:
    """``f_n = k delta^e + lam delta^e delta'`` by nonlinear least squares.

    Parametrised as ``(ln k, e, lam / k, s, normal tilt)`` (well scaled
    whatever the exponent), started at each of ``exponents0`` with ``k``
    matching the force; standard errors of ``k`` and ``lam`` by the delta
    method.

    Parameters
    ----------
    position, velocity, force : array, shape (m, D)
        Real tip position (m), its velocity (m/s), force applied to the
        environment (N) over the samples of one contact.
    normal0 : array, shape (D,)
        Starting outward unit normal.
    offset0 : float
        Start of the surface offset, m.
    resolution : float
        Force resolution for the criteria's RSS floor, N.
    free_normal : bool
        Fit the normal's tilt too.
    exponents0 : tuple of float
        Starting exponents.

    Returns
    -------
    ContactModelFit
    """
    if len(exponents0) == 0:
        raise InputError("exponents0: expected at least one starting exponent, got none")
    n0 = np.asarray(normal0, dtype=float) / np.linalg.norm(normal0)
    d0 = np.maximum(offset0 - np.asarray(position) @ n0, 0.0)
    fn = -(np.asarray(force) @ n0)
    sel = d0 > 0
    starts = []
    for e0 in exponents0:
        k_s = float(np.sum(fn[sel] * d0[sel] ** e0) / max(np.sum(d0[sel] ** (2 * e0)), 1e-300))
        starts.append(np.array([math.log(k_s if k_s > 0 else 1.0), e0, 0.0, 0.0]))
    return _fit("hunt-crossley", position, velocity, force, n0, offset0, resolution, starts,
                free_normal)


def fit_contact_models(position: np.ndarray, force: np.ndarray, normal: np.ndarray,
                       offset0: float, sample_time: float, start: int = 0,
                       stop: int | None = None, free_normal: bool = True) -> dict[str, Any]:
    """Kelvin-Voigt and Hunt-Crossley along the normal of one contact, and the choice.

    Parameters
    ----------
    position, force : array, shape (n, D)
        Real tip position (m) and force applied to the environment (N).
    normal : array, shape (D,)
        Outward unit normal (the linear fit's, the start).
    offset0 : float
        ``n . (surface point)`` of the linear fit, m (the start).
    sample_time : float
        s.
    start, stop : int
        Samples ``[start, stop)`` of the contact.
    free_normal : bool
        Fit the normal's tilt too.

    Returns
    -------
    dict
        ``kelvin_voigt`` and ``hunt_crossley`` (:class:`ContactModelFit`),
        ``preferred`` (the smaller BIC), ``delta_bic`` (BIC_KV - BIC_HC:
        positive prefers Hunt-Crossley).
    """
    from impedance_pbd.perception._friction import tip_velocity

    stop = len(position) if stop is None else int(stop)
    sl = slice(int(start), stop)
    pos = np.asarray(position, dtype=float)
    frc = np.asarray(force, dtype=float)
    vel = tip_velocity(pos, sample_time, CUTOFF)
    fn = -(frc[sl] @ (np.asarray(normal, dtype=float) / np.linalg.norm(normal)))
    dfn = np.abs(np.diff(fn))
    dfn = dfn[dfn > 0]
    res = float(np.min(dfn)) if dfn.size else 0.0
    res = max(res, float(np.spacing(np.max(np.abs(fn)))))
    kv = fit_kelvin_voigt(pos[sl], vel[sl], frc[sl], normal, offset0, res, free_normal)
    hc = fit_hunt_crossley(pos[sl], vel[sl], frc[sl], kv.normal, kv.params["surface_offset"],
                           res, free_normal)
    return {"kelvin_voigt": kv, "hunt_crossley": hc,
            "preferred": "hunt-crossley" if hc.bic < kv.bic else "kelvin-voigt",
            "delta_bic": kv.bic - hc.bic}
