"""Kalman filter and RTS smoother for velocity and acceleration (beyond the thesis: 7.2, issue 14).

The thesis differentiates positions implicitly, through the Tustin regression
(3.13)-(3.15): ``p_k - p_{k-2}`` and ``p_k - 2 p_{k-1} + p_{k-2}``, which
amplify position quantisation and force noise (through the virtual finger)
by ``2/T_s`` and ``4/T_s^2``; the errors in the regressors then bias the
damping and inertia estimates (errors in variables).  Here each component of
the identification position is the output of a kinematic chain driven by
white noise -- constant acceleration (state ``[p, p', p'']``, white jerk of
spectral density ``q``) or constant jerk (``[p, p', p'', p''']``, white snap)
-- observed with white noise of variance ``r``:

* ``r`` from the data: the larger of the quantisation variance ``Delta^2 / 12``
  (``Delta`` the smallest step of the series) and the white-noise variance
  seen by third differences, ``var(nabla^3 y) / 20``;
* ``q`` by maximum likelihood of the innovations (a bounded scalar search on
  ``log10(q / r)``, one ratio for every component so that all of them -- and
  the force -- pass through the same linear smoother);
* a forward Kalman filter and the Rauch-Tung-Striebel smoother (zero lag).

:func:`kalman_batch` then fits ``f = c + K p + B p' + M p''`` by least
squares on the smoothed states of the real tip position plus the virtual
finger driven by the force smoothed with the same operator (a linear
time-invariant operator on both sides leaves the linear model unchanged).

Units: m, s, N; ``q`` in m^2/s^5 (CA) or m^2/s^7 (CJ), ``r`` in m^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

#: smallest measurement-noise variance, m^2 (0.1 nm: below it the filter's covariances are
#: singular to rounding, and no position sensor resolves it)
R_FLOOR = 1e-20

#: Default number of states of the smoother's model: 3 = constant acceleration.
_ORDER = 3

__all__ = ["KalmanStates", "measurement_noise", "kalman_smooth", "kalman_states",
           "kalman_batch", "KalmanBatch"]


def _model(order: int, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition F and process covariance Q per unit spectral density (order = states).

    In scaled states ``z_i = x_i T_s^i`` (``F_ij = 1/(j-i)!``): the covariances of
    position and of its derivatives then have comparable sizes and the smoother's
    ``P^-1`` stays well conditioned.
    """
    F = np.eye(order)
    for i in range(order):
        for j in range(i + 1, order):
            F[i, j] = 1.0 / math.factorial(j - i)
    # Q_ij = int_0^T (T-s)^(m-1-i)/(m-1-i)! (T-s)^(m-1-j)/(m-1-j)! ds
    Q = np.empty((order, order))
    m = order - 1
    for i in range(order):
        for j in range(order):
            a, b = m - i, m - j
            Q[i, j] = (ts ** (a + b + 1) / ((a + b + 1) * math.factorial(a) * math.factorial(b))
                       * ts**i * ts**j)
    return F, Q


@numba.njit(cache=True)
def _filter(y, F, Q, r, x0, P0):  # pragma: no cover - compiled
    n = y.size
    m = F.shape[0]
    xf = np.empty((n, m))
    Pf = np.empty((n, m, m))
    xp = np.empty((n, m))
    Pp = np.empty((n, m, m))
    x = x0.copy()
    P = P0.copy()
    loglik = 0.0
    for k in range(n):
        if k > 0:
            x = F @ x
            P = F @ P @ F.T + Q
        xp[k] = x
        Pp[k] = P
        s = P[0, 0] + r
        e = y[k] - x[0]
        loglik -= 0.5 * (math.log(2.0 * math.pi * s) + e * e / s)
        g = P[:, 0] / s
        x = x + g * e
        P = P - np.outer(g, P[0, :])
        P = 0.5 * (P + P.T)
        xf[k] = x
        Pf[k] = P
    return xf, Pf, xp, Pp, loglik


@numba.njit(cache=True)
def _smooth(xf, Pf, xp, Pp, F):  # pragma: no cover - compiled
    n, m = xf.shape
    xs = xf.copy()
    for k in range(n - 2, -1, -1):
        C = Pf[k] @ F.T @ np.linalg.pinv(Pp[k + 1])
        xs[k] = xf[k] + C @ (xs[k + 1] - xp[k + 1])
    return xs


def measurement_noise(y: np.ndarray) -> float:
    """White measurement-noise variance of a sampled series, m^2 (see the module docstring).

    Parameters
    ----------
    y : array, shape (n,)

    Returns
    -------
    float
        ``max(Delta^2 / 12, var(nabla^3 y) / 20)``, at least :data:`R_FLOOR`.
    """
    y = np.asarray(y, dtype=float)
    d = np.abs(np.diff(y))
    d = d[d > 0]
    quantum = float(np.min(d)) if d.size else 0.0
    # a quantised series repeats values; a continuous one has no smallest step to speak of
    q_var = quantum**2 / 12.0 if d.size and d.size < 0.95 * (y.size - 1) else 0.0
    w_var = float(np.var(np.diff(y, 3))) / 20.0 if y.size > 4 else 0.0
    return max(q_var, w_var, R_FLOOR)


def _loglik(y, F, Q1, q, r, x0, P0) -> float:
    return float(_filter(y, F, Q1 * q, r, x0, P0)[4])


def _init(y: np.ndarray, order: int, ts: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    x0 = np.zeros(order)  # scaled states z_i = x_i T_s^i
    x0[0] = y[0]
    if y.size > 2:
        x0[1] = 0.5 * (y[2] - y[0])
    scale = max(float(np.ptp(y)), math.sqrt(r), 1e-12)
    P0 = np.diag([r] + [scale**2] * (order - 1))
    return x0, P0


def kalman_smooth(y: np.ndarray, sample_time: float, q: float, r: float, order: int = _ORDER
                  ) -> np.ndarray:
    """RTS-smoothed states of one series.

    Parameters
    ----------
    y : array, shape (n,)
        Measurements (m, or N for the force).
    sample_time : float
        s.
    q : float
        Spectral density of the driving white noise (jerk for ``order = 3``).
    r : float
        Measurement-noise variance.
    order : {3, 4}
        Number of states: 3 = constant acceleration, 4 = constant jerk.

    Returns
    -------
    ndarray, shape (n, order)
        ``[y, y', y'' (, y''')]`` smoothed.
    """
    y = np.asarray(y, dtype=float)
    F, Q1 = _model(order, sample_time)
    x0, P0 = _init(y, order, sample_time, r)
    xf, Pf, xp, Pp, _ = _filter(y, F, Q1 * q, float(r), x0, P0)
    zs = _smooth(xf, Pf, xp, Pp, F)
    return zs / sample_time ** np.arange(order)


@dataclass(frozen=True)
class KalmanStates:
    """Smoothed position, velocity, acceleration of every component.

    Attributes
    ----------
    position, velocity, acceleration : ndarray, shape (n, d)
        m, m/s, m/s^2.
    ratio : float
        ``q / r`` chosen by maximum likelihood, 1/s^5 (CA) or 1/s^7 (CJ).
    r : ndarray, shape (d,)
        Measurement-noise variances, m^2.
    order : int
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    ratio: float
    r: np.ndarray
    order: int


def _best_ratio(ys, rs, ts, order, max_samples: int = 20000) -> float:
    from scipy.optimize import minimize_scalar

    F, Q1 = _model(order, ts)
    parts = []
    for y, r in zip(ys, rs, strict=True):
        if y.size > max_samples:  # the likelihood of a long log: its middle is enough
            a = (y.size - max_samples) // 2
            y = y[a : a + max_samples]
        parts.append((y, r, *_init(y, order, ts, r)))

    def nll(lg: float) -> float:
        rho = 10.0**lg
        return -sum(_loglik(y, F, Q1, rho * r, r, x0, P0) for y, r, x0, P0 in parts)

    res = minimize_scalar(nll, bounds=(-2.0, 22.0), method="bounded",
                          options={"xatol": 1e-3})
    return float(10.0**res.x)


def kalman_states(position: np.ndarray, sample_time: float, order: int = _ORDER,
                  ratio: float | None = None) -> KalmanStates:
    """Smoothed states of every column of ``position`` with the noise from the data.

    Parameters
    ----------
    position : array, shape (n, d)
        m.
    sample_time : float
        s.
    order : {3, 4}
        Constant-acceleration (3) or constant-jerk (4) model.
    ratio : float, optional
        ``q / r``; default by maximum likelihood (one ratio for all columns).

    Returns
    -------
    KalmanStates
    """
    p = np.asarray(position, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    rs = np.array([measurement_noise(p[:, j]) for j in range(p.shape[1])])
    rho = _best_ratio([p[:, j] for j in range(p.shape[1])], rs, sample_time, order) \
        if ratio is None else float(ratio)
    out = np.stack([kalman_smooth(p[:, j], sample_time, rho * rs[j], rs[j], order)
                    for j in range(p.shape[1])], axis=1)  # (n, d, order)
    return KalmanStates(out[:, :, 0], out[:, :, 1], out[:, :, 2], rho, rs, order)


@dataclass(frozen=True)
class KalmanBatch:
    """Batch fit of ``f = c + K p + B p' + M p''`` on Kalman-smoothed signals.

    Attributes
    ----------
    c : ndarray, shape (d,)
    K, B, M : ndarray, shape (d, d)
        ``Theta_I`` layout (row = position component), N/m, N s/m, kg.
    sigma_K, sigma_B, sigma_M : ndarray, shape (d, d)
        Standard errors (white-residual formula; the smoothed rows are
        correlated, so these are lower bounds).
    ratio : float
        ``q / r`` of the smoother.
    order : int
    residual_rms : ndarray, shape (d,)
        N.
    """

    c: np.ndarray
    K: np.ndarray
    B: np.ndarray
    M: np.ndarray
    sigma_K: np.ndarray
    sigma_B: np.ndarray
    sigma_M: np.ndarray
    ratio: float
    order: int
    residual_rms: np.ndarray


def kalman_batch(position: np.ndarray, force: np.ndarray, K_v: float, B_v: float,
                 sample_time: float, start: int, stop: int, order: int = 4,
                 states: KalmanStates | None = None) -> KalmanBatch:
    """Least squares of the local model on Kalman-smoothed states.

    The real tip position is smoothed (:func:`kalman_states`, noise from the
    data), the force by the same linear operator (``f~`` and its rate
    ``f~'``); the virtual soft finger (3.6) is driven by ``f~`` and its rate
    and acceleration follow from its own equation, ``B_v dp' = f~ - K_v dp``
    and ``B_v dp'' = f~' - K_v dp'``.  Then ``f~ = c + K p + B p' + M p''``
    with ``p = x~ + dp`` (3.7) and its derivatives, by least squares over the
    segment.  Position noise thus enters only through the smoothed states,
    force noise only through the smoothed force.

    Parameters
    ----------
    position : array, shape (n, d)
        Real tip position over the identified axes, whole log, m.
    force : array, shape (n, d)
        Force applied to the environment, N.
    K_v, B_v : float
        Virtual soft finger, N/m, N s/m.
    sample_time : float
        s.
    start, stop : int
        Segment ``[start, stop)``.
    order : {3, 4}
        Constant acceleration (3) or constant jerk (4, default: the smoother
        then follows a changing acceleration without lag, which the inertia
        estimate needs).
    states : KalmanStates, optional
        Precomputed :func:`kalman_states` of ``position`` (reused across segments).

    Returns
    -------
    KalmanBatch
    """
    from impedance_pbd.perception._vsf import virtual_soft_finger

    ks = kalman_states(position, sample_time, order) if states is None else states
    f = np.asarray(force, dtype=float)
    d = f.shape[1]
    # the same linear operator on the force (the gains depend on q/r only)
    st = np.stack([kalman_smooth(f[:, j], sample_time, ks.ratio, 1.0, ks.order)
                   for j in range(d)], axis=1)
    fs, fd = st[:, :, 0], st[:, :, 1]
    dp = virtual_soft_finger(fs, K_v, B_v, sample_time)
    dpd = (fs - K_v * dp) / B_v
    dpdd = (fd - K_v * dpd) / B_v
    sl = slice(int(start), int(stop))
    X = np.hstack([np.ones((int(stop) - int(start), 1)), (ks.position + dp)[sl],
                   (ks.velocity + dpd)[sl], (ks.acceleration + dpdd)[sl]])
    Y = fs[sl]
    cn = np.linalg.norm(X, axis=0)
    cn = np.where(cn > 0, cn, 1.0)
    theta, *_ = np.linalg.lstsq(X / cn, Y, rcond=None)
    theta = theta / cn[:, None]
    res = Y - X @ theta
    m = X.shape[0]
    s2 = np.sum(res**2, axis=0) / max(m - X.shape[1], 1)
    cov = np.linalg.pinv(X.T @ X)
    sig = np.sqrt(np.outer(np.maximum(np.diag(cov), 0.0), s2))
    blk = lambda a, i: a[1 + i * d : 1 + (i + 1) * d]  # noqa: E731
    return KalmanBatch(c=theta[0], K=blk(theta, 0), B=blk(theta, 1), M=blk(theta, 2),
                       sigma_K=blk(sig, 0), sigma_B=blk(sig, 1), sigma_M=blk(sig, 2),
                       ratio=ks.ratio, order=ks.order,
                       residual_rms=np.sqrt(np.mean(res**2, axis=0)))
