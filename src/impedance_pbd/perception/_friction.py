"""Friction-aware contact identification (beyond the thesis: its section 7.2, issue 14).

The thesis's local model ``f = c + K p + B p' + M p''`` is linear: a Coulomb
friction force along the surface, ``mu f_n`` directed along the sliding
velocity, is not in it, so the linear fit absorbs the drag into ``K``, ``B``
and tilts the normal (README, "Trust on logs the project did not make").
Here the force along the surface is modelled, given the contact normal ``n``,
as (force applied *to* the environment, so friction points along the tip's
sliding velocity)

    f_t = mu f_n v_t / sqrt(|v_t|^2 + v_eps^2) + b_t v_t,     f_n = -n . f > 0,

with ``v_t`` the tip's velocity along the surface and ``v_eps`` the
regularisation velocity of the project's simulator (``v_eps -> 0`` is exact
Coulomb).  ``mu`` (dimensionless) and the viscous ``b_t`` (N s/m) enter
linearly, so they follow from least squares over the samples that slide
(``|v_t| > min_speed``; while the tip sticks the friction force is anywhere
inside the cone and says nothing about ``mu``) -- in batch form per contact
segment (:func:`friction_batch`, Newey-West standard errors) and recursively
with exponential forgetting in time (:func:`friction_recursive`).  The
normal impedance with the friction removed (:func:`friction_aware_fit`) is
the thesis's batch fit (3.44) on the force minus the estimated friction
force, the virtual soft finger recomputed on that force.

Units: m, N, s.  Arrays are ``(n_samples, d)`` over the identified axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.signal import lfilter

from impedance_pbd.defaults import POSITION_FILTER_HZ
from impedance_pbd.perception._regression import tustin_rows
from impedance_pbd.perception._vsf import virtual_soft_finger

__all__ = [
    "FrictionEstimate",
    "FrictionTrack",
    "tip_velocity",
    "friction_regressors",
    "friction_batch",
    "friction_force",
    "friction_recursive",
    "friction_aware_fit",
    "FrictionAwareFit",
    "friction_setpoint_offset",
]

#: regularisation velocity of the project's simulator (contact.CoulombFriction), m/s
V_EPS = 1e-3
#: samples slower than this along the surface are sticking or reversing, m/s
MIN_SPEED = 3e-3
#: the friction-aware normal stays within this angle of the linear fit's, deg
MAX_TILT_DEG = 10.0
#: below this |mu| along the linear normal the friction-aware fit keeps that normal
NEGLIGIBLE_MU = 0.02
#: regularisation velocities tried when none is given (profile of the residual), m/s
V_EPS_GRID = (1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3)


@dataclass(frozen=True)
class FrictionEstimate:
    """Coulomb + viscous friction along the surface of one contact segment.

    Attributes
    ----------
    mu : float
        Coulomb coefficient (dimensionless).
    b_t : float
        Viscous friction along the surface, N s/m.
    mu_stderr, b_t_stderr : float
        Newey-West (autocorrelation-consistent) standard errors.
    n_sliding : int
        Samples used (tangential speed above ``min_speed``).
    speed_range : (float, float)
        Smallest and largest tangential speed used, m/s.
    residual_rms : float
        RMS of the tangential force residual, N.
    v_eps, min_speed : float
        m/s.
    """

    mu: float
    b_t: float
    mu_stderr: float
    b_t_stderr: float
    n_sliding: int
    speed_range: tuple[float, float]
    residual_rms: float
    v_eps: float
    min_speed: float

    def to_dict(self, z: float = 1.959963984540054) -> dict[str, Any]:
        """JSON-ready, with ``z``-sigma intervals (default 95 %)."""
        return {
            "mu": self.mu, "mu_stderr": self.mu_stderr,
            "mu_interval": (self.mu - z * self.mu_stderr, self.mu + z * self.mu_stderr),
            "b_t": self.b_t, "b_t_stderr": self.b_t_stderr,
            "b_t_interval": (self.b_t - z * self.b_t_stderr, self.b_t + z * self.b_t_stderr),
            "n_sliding": self.n_sliding, "speed_range": self.speed_range,
            "residual_rms": self.residual_rms, "v_eps": self.v_eps,
            "min_speed": self.min_speed,
        }


@dataclass(frozen=True)
class FrictionTrack:
    """Recursive friction estimate, one value per sample (NaN before enough sliding data).

    Attributes
    ----------
    mu, b_t : ndarray, shape (n,)
        Dimensionless, N s/m.
    mu_sigma, b_t_sigma : ndarray, shape (n,)
        Standard errors of the exponentially weighted fit (white-residual formula).
    sliding : ndarray of bool, shape (n,)
        Samples that entered the fit.
    """

    mu: np.ndarray
    b_t: np.ndarray
    mu_sigma: np.ndarray
    b_t_sigma: np.ndarray
    sliding: np.ndarray


def tip_velocity(position: np.ndarray, sample_time: float,
                 cutoff: float = POSITION_FILTER_HZ) -> np.ndarray:
    """Velocity of the real tip: zero-phase low-pass (2nd order) then central differences.

    Parameters
    ----------
    position : array, shape (n, d)
        m.
    sample_time : float
        s.
    cutoff : float
        Low-pass cut-off, Hz (capped at a fifth of the Nyquist frequency);
        0 = none.

    Returns
    -------
    ndarray, shape (n, d)
        m/s.
    """
    from impedance_pbd.signals import butter_lowpass

    p = np.asarray(position, dtype=float)
    fs = 1.0 / sample_time
    if cutoff > 0 and p.shape[0] > 30:
        p = butter_lowpass(p, min(cutoff, 0.1 * fs), fs, order=2, zero_phase=True)
    return np.gradient(p, sample_time, axis=0)


def friction_regressors(force: np.ndarray, velocity: np.ndarray, normal: np.ndarray,
                        v_eps: float = V_EPS
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Normal force, tangential force, tangential velocity and speed.

    Parameters
    ----------
    force : array, shape (n, d)
        Force applied to the environment, N.
    velocity : array, shape (n, d)
        Tip velocity, m/s.
    normal : array, shape (d,)
        Outward unit normal.
    v_eps : float
        m/s.

    Returns
    -------
    f_n : ndarray, shape (n,)
        ``-n . f`` (positive when pressing), N.
    f_t : ndarray, shape (n, d)
        Force along the surface, N.
    v_t : ndarray, shape (n, d)
        Velocity along the surface, m/s.
    speed : ndarray, shape (n,)
        ``|v_t|``, m/s.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    f = np.asarray(force, dtype=float)
    v = np.asarray(velocity, dtype=float)
    fdot = f @ n
    f_t = f - np.outer(fdot, n)
    v_t = v - np.outer(v @ n, n)
    return -fdot, f_t, v_t, np.linalg.norm(v_t, axis=1)


def _design(f_n, v_t, speed, v_eps):
    """Stacked regressors (rows = sample x tangential component) for (mu, b_t)."""
    unit = v_t / np.sqrt(speed**2 + v_eps**2)[:, None]
    x_mu = f_n[:, None] * unit  # (n, d)
    return x_mu, v_t


def _hac(x: np.ndarray, e: np.ndarray, lags: int) -> np.ndarray:
    """Newey-West covariance of least squares with per-sample blocks.

    ``x``: (n, d, p) regressors, ``e``: (n, d) residuals; the score of sample
    k is ``sum_j x[k, j, :] e[k, j]``.
    """
    u = np.einsum("kjp,kj->kp", x, e)
    xtx = np.einsum("kjp,kjq->pq", x, x)
    s = u.T @ u
    for lag in range(1, lags + 1):
        w = 1.0 - lag / (lags + 1.0)
        g = u[lag:].T @ u[:-lag]
        s += w * (g + g.T)
    inv = np.linalg.pinv(xtx)
    return inv @ s @ inv


def friction_batch(
    position: np.ndarray,
    force: np.ndarray,
    normal: np.ndarray,
    sample_time: float,
    start: int = 0,
    stop: int | None = None,
    *,
    v_eps: float | None = V_EPS,
    min_speed: float = MIN_SPEED,
    viscous: bool = True,
    velocity: np.ndarray | None = None,
) -> FrictionEstimate | None:
    """Batch least squares of ``mu`` and ``b_t`` on a contact segment.

    Parameters
    ----------
    position : array, shape (n, d)
        Real tip position (not the virtual finger's), m.
    force : array, shape (n, d)
        Force applied to the environment, N.
    normal : array, shape (d,)
        Outward unit normal of the segment.
    sample_time : float
        s.
    start, stop : int
        Samples ``[start, stop)`` of the segment.
    v_eps : float or None
        Regularisation velocity of the friction law, m/s (0 = exact Coulomb);
        None: the value of :data:`V_EPS_GRID` with the smallest residual (an
        engine with exact Coulomb friction prefers the smallest, the
        project's simulator its 1 mm/s).
    min_speed : float
        Samples sliding slower than this are left out, m/s.
    viscous : bool
        Fit ``b_t`` too (else ``b_t = 0``).
    velocity : array, shape (n, d), optional
        Tip velocity, m/s (default :func:`tip_velocity`).

    Returns
    -------
    FrictionEstimate or None
        None when fewer than 20 samples slide.
    """
    stop = len(position) if stop is None else int(stop)
    v = tip_velocity(position, sample_time) if velocity is None else np.asarray(velocity)
    if v_eps is None:
        fits = [friction_batch(position, force, normal, sample_time, start, stop, v_eps=e,
                               min_speed=min_speed, viscous=viscous, velocity=v)
                for e in V_EPS_GRID]
        ok = [x for x in fits if x is not None]
        return min(ok, key=lambda x: x.residual_rms) if ok else None
    sl = slice(int(start), stop)
    f_n, f_t, v_t, speed = friction_regressors(np.asarray(force)[sl], v[sl], normal, v_eps)
    use = (speed > min_speed) & (f_n > 0)
    if int(use.sum()) < 20:
        return None
    x_mu, x_b = _design(f_n[use], v_t[use], speed[use], v_eps)
    X = np.stack([x_mu, x_b], axis=2) if viscous else x_mu[:, :, None]  # (m, d, p)
    y = f_t[use]
    A = X.reshape(-1, X.shape[2])
    theta, *_ = np.linalg.lstsq(A, y.reshape(-1), rcond=None)
    e = y - np.einsum("kjp,p->kj", X, theta)
    m = int(use.sum())
    lags = max(int(4 * (m / 100.0) ** (2.0 / 9.0)), int(round(0.05 / sample_time)))
    cov = _hac(X, e, min(lags, m - 1))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    mu = float(theta[0])
    b_t = float(theta[1]) if viscous else 0.0
    return FrictionEstimate(
        mu=mu, b_t=b_t, mu_stderr=float(se[0]), b_t_stderr=float(se[1]) if viscous else 0.0,
        n_sliding=m, speed_range=(float(speed[use].min()), float(speed[use].max())),
        residual_rms=float(np.sqrt(np.mean(np.sum(e**2, axis=1)))), v_eps=float(v_eps),
        min_speed=float(min_speed))


def friction_force(force: np.ndarray, velocity: np.ndarray, normal: np.ndarray, mu: float,
                   b_t: float, v_eps: float = V_EPS) -> np.ndarray:
    """Model friction force along the surface (applied to the environment).

    ``mu f_n v_t / sqrt(|v_t|^2 + v_eps^2) + b_t v_t`` with ``f_n = max(-n . f, 0)``.

    Parameters
    ----------
    force : array, shape (n, d)
        Force applied to the environment (for ``f_n``), N.
    velocity : array, shape (n, d)
        Tip velocity, m/s.
    normal : array, shape (d,)
        Outward unit normal.
    mu, b_t : float
        Coulomb coefficient, viscous friction (N s/m).
    v_eps : float
        Regularisation velocity, m/s.

    Returns
    -------
    ndarray, shape (n, d)
        N.
    """
    f_n, _, v_t, speed = friction_regressors(force, velocity, normal, v_eps)
    x_mu, x_b = _design(np.maximum(f_n, 0.0), v_t, speed, max(v_eps, 1e-12))
    return mu * x_mu + b_t * x_b


def friction_recursive(
    position: np.ndarray,
    force: np.ndarray,
    normal: np.ndarray,
    sample_time: float,
    *,
    half_life: float = 1.0,
    v_eps: float = V_EPS,
    min_speed: float = MIN_SPEED,
    velocity: np.ndarray | None = None,
) -> FrictionTrack:
    """Recursive (exponentially forgetting) least squares of ``mu`` and ``b_t``.

    ``R_k = lam R_{k-1} + X_k^T X_k``, ``Q_k = lam Q_{k-1} + X_k^T f_t,k`` over
    the sliding samples (others only forget), ``lam = 2^(-T_s / half_life)``
    (the thesis's time half-life T_H); ``theta_k = R_k^-1 Q_k``.  Computed for
    all samples at once with first-order recursive filters.

    Parameters
    ----------
    position, force : array, shape (n, d)
        Real tip position (m) and force applied to the environment (N) of one
        contact (the estimate starts from nothing at sample 0).
    normal : array, shape (d,)
    sample_time, half_life : float
        s.
    v_eps, min_speed : float
        m/s.
    velocity : array, shape (n, d), optional
        m/s.

    Returns
    -------
    FrictionTrack
    """
    v = tip_velocity(position, sample_time) if velocity is None else np.asarray(velocity)
    f_n, f_t, v_t, speed = friction_regressors(force, v, normal, v_eps)
    use = (speed > min_speed) & (f_n > 0)
    x_mu, x_b = _design(f_n, v_t, speed, v_eps)
    w = use.astype(float)
    lam = 2.0 ** (-sample_time / half_life)

    def acc(series: np.ndarray) -> np.ndarray:
        return lfilter([1.0], [1.0, -lam], series * w)

    r00 = acc(np.sum(x_mu * x_mu, axis=1))
    r01 = acc(np.sum(x_mu * x_b, axis=1))
    r11 = acc(np.sum(x_b * x_b, axis=1))
    q0 = acc(np.sum(x_mu * f_t, axis=1))
    q1 = acc(np.sum(x_b * f_t, axis=1))
    ff = acc(np.sum(f_t * f_t, axis=1))
    cnt = acc(np.ones_like(w))
    det = r00 * r11 - r01**2
    ok = (cnt > 20.0) & (det > 1e-12 * np.maximum(r00 * r11, 1e-300))
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.where(ok, (r11 * q0 - r01 * q1) / det, np.nan)
        b = np.where(ok, (r00 * q1 - r01 * q0) / det, np.nan)
        sse = np.maximum(ff - (mu * q0 + b * q1), 0.0)
        dof = np.maximum(cnt * max(1, f_t.shape[1] - 1) - 2.0, 1.0)
        s2 = sse / dof
        mu_sig = np.sqrt(s2 * r11 / det)
        b_sig = np.sqrt(s2 * r00 / det)
    return FrictionTrack(mu=mu, b_t=b, mu_sigma=np.where(ok, mu_sig, np.nan),
                         b_t_sigma=np.where(ok, b_sig, np.nan), sliding=use)


@dataclass(frozen=True)
class FrictionAwareFit:
    """Joint fit of the thesis's linear model and friction along the surface.

    Attributes
    ----------
    theta_I : ndarray, shape (1 + 3d, d)
        ``[c^T; K^T; B^T; M^T]`` of the normal impedance, friction removed (3.18).
    c : ndarray, shape (d,)
    K, B, M : ndarray, shape (d, d)
        N, N/m, N s/m, kg (``Theta_I`` layout: row = position component).
    normal : ndarray, shape (d,)
        Outward normal of ``K`` (over the excited directions).
    friction : FrictionEstimate or None
        ``mu``, ``b_t`` with Newey-West errors, fitted along ``normal``.
    mu_joint, b_t_joint : float
        The friction coefficients of the joint regression itself.
    n_rows : int
        Regression rows used (static-friction rows are left out).
    residual_rms : ndarray, shape (d,)
        N (Tustin output, 4x the force scale).
    """

    theta_I: np.ndarray
    normal: np.ndarray
    friction: FrictionEstimate | None
    mu_joint: float
    b_t_joint: float
    n_rows: int
    residual_rms: np.ndarray

    @property
    def c(self) -> np.ndarray:
        return self.theta_I[0]

    @property
    def K(self) -> np.ndarray:
        d = self.theta_I.shape[1]
        return self.theta_I[1 : 1 + d]

    @property
    def B(self) -> np.ndarray:
        d = self.theta_I.shape[1]
        return self.theta_I[1 + d : 1 + 2 * d]

    @property
    def M(self) -> np.ndarray:
        d = self.theta_I.shape[1]
        return self.theta_I[1 + 2 * d :]


def _tustin_sum(x: np.ndarray, k0: int, k1: int) -> np.ndarray:
    return x[k0:k1] + 2.0 * x[k0 - 1 : k1 - 1] + x[k0 - 2 : k1 - 2]


def friction_aware_fit(
    position: np.ndarray,
    force: np.ndarray,
    normal: np.ndarray,
    start: int,
    stop: int,
    sample_time: float,
    K_v: float,
    B_v: float,
    *,
    v_eps: float | None = None,
    min_speed: float = MIN_SPEED,
    static_tolerance: float = 0.02,
    iterations: int = 4,
    axes: tuple[int, ...] | None = None,
) -> FrictionAwareFit:
    """The normal impedance with the friction removed, and the friction along the surface.

    One least-squares problem over the Tustin rows (3.13)-(3.15) of the
    segment: every force component ``b`` is ``phi_b = psi_I^T Theta_I[:, b] +
    mu G_b + b_t W_b`` with ``G = Tustin sum of f_n v_t / sqrt(|v_t|^2 +
    v_eps^2)`` and ``W`` that of ``v_t`` (``mu``, ``b_t`` shared by the
    components); so the linear part no longer absorbs the drag.  Rows where
    the tip sticks under a tangential load (static friction: speed below
    ``min_speed`` and ``|f_t|`` above ``static_tolerance f_n`` plus the noise)
    are left out -- no model of friction predicts that force.  The normal
    is the one that minimises the residual of this joint fit (a bounded
    simplex search in the tangent plane of the starting normal, within
    :data:`MAX_TILT_DEG`), unless the friction along the starting normal is
    negligible (``|mu| <`` :data:`NEGLIGIBLE_MU`): then there is no drag to
    remove and, a one-way slide letting a tilt trade for a change of ``mu``,
    the residual alone cannot place the normal.  (Iterating the SVD normal
    (F.2) of the joint ``K`` instead diverges: a tilt moves part of ``f_n``
    into the friction regressor, which tilts ``K`` further; the
    self-consistent root of that map is not the true normal either.)
    Finally ``mu`` and ``b_t`` are refitted along that normal with
    Newey-West errors (:func:`friction_batch`).

    Parameters
    ----------
    position, force : array, shape (n, D)
        Real tip position (m) and force applied to the environment (N), the
        whole log (``D = 3``, base frame, or only the identified axes).
    normal : array, shape (d,)
        Starting outward normal (the linear fit's), over ``axes``.
    start, stop : int
        Segment ``[start, stop)``.
    sample_time, K_v, B_v : float
        s, N/m, N s/m (the estimator's virtual soft finger).
    v_eps : float or None
        Regularisation velocity, m/s; None: chosen by the residual of
        :func:`friction_batch` along the starting normal (:data:`V_EPS_GRID`).
    min_speed : float
        m/s.
    static_tolerance : float
        Fraction of ``f_n``.
    iterations : int
        Scale of the simplex search's iteration budget (0: keep ``normal``).
    axes : tuple of int, optional
        Identified columns of ``position``/``force`` (default all).  The
        friction acts in the whole tangent plane: its regressors are formed
        from all ``D`` columns (a planar identification of a tip that also
        slides across the plane would otherwise see only part of the drag),
        the linear model over ``axes``; the normal has no component outside
        them.

    Returns
    -------
    FrictionAwareFit
    """
    pos_full = np.asarray(position, dtype=float)
    f_full = np.asarray(force, dtype=float)
    ax = list(range(pos_full.shape[1])) if axes is None else list(axes)
    pos, f = pos_full[:, ax], f_full[:, ax]
    d = pos.shape[1]
    ts = float(sample_time)
    vel = tip_velocity(pos_full, ts)
    p = pos + virtual_soft_finger(f, K_v, B_v, ts)
    k0, k1 = int(start) + 2, int(stop)
    if k1 - k0 < 4 * (1 + 3 * d):
        raise ValueError(f"segment [{start}, {stop}) too short for the friction-aware fit")

    def full(n_d: np.ndarray) -> np.ndarray:
        out = np.zeros(pos_full.shape[1])
        out[ax] = n_d
        return out

    psi, phi = tustin_rows(p, f, k0, k1, ts)  # (3.14)-(3.15), as the linear fit
    n_par = psi.shape[1]
    mean_f = f[start:stop].mean(axis=0)
    n0 = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    n0 = n0 if float(n0 @ mean_f) <= 0 else -n0
    noise = float(np.std(np.diff(f[start:stop], axis=0))) / math.sqrt(2.0)
    first = friction_batch(pos_full, f_full, full(n0), ts, start, stop, v_eps=v_eps,
                           min_speed=min_speed, velocity=vel)
    if v_eps is None:
        v_eps = first.v_eps if first is not None else V_EPS
    keep = _sliding_rows(f_full, vel, full(n0), v_eps, min_speed, static_tolerance, noise,
                         k0, k1)
    solve = _joint_solver(psi[keep], phi[keep], keep, f_full, vel, ax, full, v_eps, k0, k1)
    n_d = n0
    # without friction to remove the linear normal stands (a one-way slide lets a tilt
    # trade for a change of mu, so the residual alone cannot place the normal there)
    if d > 1 and iterations > 0 and first is not None and abs(first.mu) >= NEGLIGIBLE_MU:
        n_d = _residual_normal(solve, n0, iterations)
    sol, e = solve(n_d)
    theta_I = sol[:-2].reshape(d, n_par).T
    rms = np.sqrt(np.mean(e.reshape(-1, d) ** 2, axis=0))
    fr = friction_batch(pos_full, f_full, full(n_d), ts, start, stop, v_eps=None,
                        min_speed=min_speed, velocity=vel)
    return FrictionAwareFit(theta_I=theta_I, normal=n_d, friction=fr, mu_joint=float(sol[-2]),
                            b_t_joint=float(sol[-1]), n_rows=int(keep.sum()), residual_rms=rms)


def _sliding_rows(f_full: np.ndarray, vel: np.ndarray, n_full: np.ndarray, v_eps: float,
                  min_speed: float, static_tolerance: float, noise: float, k0: int,
                  k1: int) -> np.ndarray:
    """Tustin rows ``k0..k1-1`` (bool mask) none of whose three samples sticks under a
    tangential load (speed below ``min_speed`` and ``|f_t|`` above
    ``static_tolerance f_n`` plus three times the force ``noise``)."""
    _, f_t0, _, speed0 = friction_regressors(f_full, vel, n_full, v_eps)
    f_n0 = -(f_full @ n_full)
    static = (speed0 < min_speed) & (np.linalg.norm(f_t0, axis=1)
                                     > static_tolerance * np.abs(f_n0) + 3.0 * noise)
    return ~(static[k0:k1] | static[k0 - 1 : k1 - 1] | static[k0 - 2 : k1 - 2])


def _joint_solver(ps: np.ndarray, phi: np.ndarray, keep: np.ndarray, f_full: np.ndarray,
                  vel: np.ndarray, ax: list[int], full: Any, v_eps: float, k0: int, k1: int):
    """The joint least squares for a given normal: ``solve(n_d) -> (sol, residual)``.

    ``sol`` is ``Theta_I`` (column by column, ``d (1 + 3d)``) followed by ``mu`` and
    ``b_t``; the rows are the kept Tustin rows ``ps`` (m, 1 + 3d), ``phi`` (m, d) of
    every force component, the two friction columns shared by the components (their
    Tustin sums of :func:`_design`'s regressors along ``n_d``); columns equilibrated.
    """
    m, n_par = ps.shape
    d = phi.shape[1]
    y = phi.reshape(-1)
    A = np.zeros((m * d, n_par * d + 2))
    for b in range(d):
        A[b::d, b * n_par : (b + 1) * n_par] = ps

    def solve(n_d: np.ndarray):
        f_n, _, v_t, speed = friction_regressors(f_full, vel, full(n_d), v_eps)
        x_mu, x_b = _design(np.maximum(f_n, 0.0), v_t, speed, max(v_eps, 1e-12))
        x_mu, x_b = x_mu[:, ax], x_b[:, ax]
        A[:, -2] = _tustin_sum(x_mu, k0, k1)[keep].reshape(-1)
        A[:, -1] = _tustin_sum(x_b, k0, k1)[keep].reshape(-1)
        cn = np.linalg.norm(A, axis=0)
        cn = np.where(cn > 0, cn, 1.0)
        sol, *_ = np.linalg.lstsq(A / cn, y, rcond=None)
        sol = sol / cn
        return sol, y - A @ sol

    return solve


def _residual_normal(solve: Any, n0: np.ndarray, iterations: int) -> np.ndarray:
    """The normal within :data:`MAX_TILT_DEG` of ``n0`` minimising the joint residual:
    a bounded Nelder-Mead search over the tangent-plane parameters around ``n0``."""
    from scipy.optimize import minimize

    d = n0.size
    _, _, vt0 = np.linalg.svd(n0[None, :])
    tangents = vt0[1:]  # (d-1, d)

    def normal_of(a: np.ndarray) -> np.ndarray:
        v = n0 + a @ tangents
        return v / np.linalg.norm(v)

    def cost(a: np.ndarray) -> float:
        return float(np.sum(solve(normal_of(a))[1] ** 2))

    lim = math.tan(math.radians(MAX_TILT_DEG))
    res = minimize(cost, np.zeros(d - 1), method="Nelder-Mead",
                   bounds=[(-lim, lim)] * (d - 1),
                   options={"xatol": 1e-6, "fatol": 1e-12, "initial_simplex":
                            np.vstack([np.zeros(d - 1), 0.02 * np.eye(d - 1)]),
                            "maxiter": 100 * iterations})
    return normal_of(np.asarray(res.x))


def friction_setpoint_offset(segment: Any, position: np.ndarray, force: np.ndarray,
                             normal: np.ndarray, sample_time: float, k_p: float,
                             source: str = "<log>") -> np.ndarray:
    """Setpoint lead along the surface that makes the tangential spring supply the drag.

    ``f_fric(t) / k_p`` with ``f_fric`` the identified friction force
    (:func:`friction_force`: ``mu f_n v_t / sqrt(|v_t|^2 + v_eps^2) + b_t v_t``)
    evaluated on the demonstrated (smoothed) motion and normal force: with
    ``K_x = k_f n n^T + k_p (I - n n^T)`` (F.3) a tangential offset ``e``
    pushes with ``k_p e`` along the surface, which is what the friction takes.

    Parameters
    ----------
    segment : Segment
        The contact segment whose ``quality["friction"]`` is used.
    position, force : array, shape (m, 3)
        Demonstrated (smoothed) position (m) and force on the environment (N)
        of the constrained span, base frame.
    normal : array, shape (3,)
        Outward normal of the span.
    sample_time : float
        s.
    k_p : float
        Controller stiffness across the normal, N/m.
    source : str
        For the error message.

    Returns
    -------
    ndarray, shape (m, 3)
        m, along the surface (no normal component).
    """
    from impedance_pbd.errors import InputError

    q = (segment.quality or {}).get("friction") if segment is not None else None
    if not q or q.get("mu") is None:
        where = ("" if segment is None else
                 f"; the contact at {segment.start_time:.3f}-{segment.end_time:.3f} s does not")
        raise InputError(f"{source}: friction compensation needs the friction along the "
                         "surface, identified only where the contact slides (faster than "
                         f"{MIN_SPEED * 1e3:g} mm/s; identify(..., friction=True)){where}")
    vel = np.gradient(np.asarray(position, dtype=float), sample_time, axis=0)
    f_fr = friction_force(force, vel, normal, float(q["mu"]), float(q["b_t"]),
                          float(q["v_eps"]))
    return f_fr / float(k_p)
