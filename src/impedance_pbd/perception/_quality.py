"""What a segment's data can support: excitation per direction and honest intervals.

Two questions the thesis leaves open (its section 7.2 asks for more robust
identification) and that decide whether an identified number can be trusted:

* **Excitation.**  The stiffness along a direction is only determined when the
  virtual-finger position ``p = x + f / K_v`` (3.7) moved along it by more than
  its noise.  Where it did not, the regression still returns a number: with
  force noise on a direction the tip never moved along, ``p`` varies only by
  ``f / K_v`` and the fit returns the finger itself, ``K = K_v``, to five
  digits.  :func:`excitation` splits the segment's ``p`` into its slow part
  (a centred moving average) and the rest, and calls a principal direction of
  the slow motion *excited* when its RMS amplitude exceeds both
  ``EXCITATION_SNR`` times the fast part's along it and ``EXCITATION_MIN``.
* **Intervals.**  The thesis's uncertainty (3.29) ``sqrt(A S R^-1)`` is a
  scaled ellipsoid, not a confidence interval: the Tustin rows (3.14) are a
  moving sum of three samples, so their residuals are correlated, and the
  prefilter correlates them further.  :func:`linear_stderr` gives the
  standard error of any linear function ``w^T theta`` of one output's
  parameters with a heteroscedasticity-and-autocorrelation-consistent
  (Newey-West, Bartlett-kernel) covariance, ``(Psi^T Psi)^-1 Omega
  (Psi^T Psi)^-1``; the reported intervals are ``+- z stderr`` with ``z`` for
  ``CONFIDENCE`` (95 %), floored by the data's numerical resolution.

See ``docs/theory.md`` (identification quality).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.stats import norm as _normal

from impedance_pbd import defaults as D
from impedance_pbd.perception._regression import tustin_rows

__all__ = ["Excitation", "excitation", "linear_stderr", "z_value"]

_CHUNK = 65536


@dataclass(frozen=True)
class Excitation:
    """Excitation of a segment per principal direction of the identified axes.

    Attributes
    ----------
    directions : ndarray, shape (d, d)
        Columns: principal directions of the slow VSF motion (identified
        axes), largest first.
    amplitude : ndarray, shape (d,)
        RMS amplitude of the slow motion along each, m.
    noise : ndarray, shape (d,)
        RMS of the fast part along each, m.
    excited : ndarray of bool, shape (d,)
    """

    directions: np.ndarray
    amplitude: np.ndarray
    noise: np.ndarray
    excited: np.ndarray

    @property
    def basis(self) -> np.ndarray:
        """Orthonormal basis of the excited subspace, shape (d, m)."""
        return self.directions[:, self.excited]

    def along(self, u: np.ndarray) -> float:
        """Fraction ``|E^T u|`` of unit vector ``u`` that lies in the excited subspace."""
        E = self.basis
        return float(np.linalg.norm(E.T @ np.asarray(u, float))) if E.size else 0.0


def excitation(p: np.ndarray, sample_time: float, window: float = 0.05,
               snr: float = D.EXCITATION_SNR, minimum: float = D.EXCITATION_MIN) -> Excitation:
    """Excitation of the stiffness per direction from a segment's VSF positions.

    Parameters
    ----------
    p : array, shape (n, d)
        Virtual-finger positions of the segment, identified axes, m.
    sample_time : float
        s.
    window : float
        Length of the centred moving average that separates slow motion from
        noise, s (50 ms: 20 Hz, above any demonstrated motion).
    snr : float
        Least ratio of slow to fast RMS amplitude for an excited direction.
    minimum : float
        Least RMS amplitude of an excited direction, m.

    Returns
    -------
    Excitation
    """
    p = np.asarray(p, dtype=float)
    n, d = p.shape
    w = max(3, int(round(window / sample_time)) | 1)
    if n < 2 * w:
        w = max(1, (n // 4) | 1)
    slow = uniform_filter1d(p, size=w, axis=0, mode="nearest")
    fast = p - slow
    slow = slow - slow.mean(axis=0)
    cs = slow.T @ slow / max(n, 1)
    cf = fast.T @ fast / max(n, 1)
    lam, U = np.linalg.eigh(0.5 * (cs + cs.T))
    order = np.argsort(lam)[::-1]
    lam, U = np.maximum(lam[order], 0.0), U[:, order]
    amp = np.sqrt(lam)
    noise = np.sqrt(np.maximum(np.einsum("ij,ik,kj->j", U, cf, U), 0.0))
    excited = (amp > minimum) & (amp > snr * noise)
    return Excitation(U, amp, noise, excited)


def z_value(confidence: float = D.CONFIDENCE) -> float:
    """Two-sided normal quantile for ``confidence`` (1.96 for 95 %)."""
    return float(_normal.ppf(0.5 + 0.5 * confidence))


def linear_stderr(p: np.ndarray, f: np.ndarray, start: int, stop: int, ts: float,
                  theta_I: np.ndarray, R_inv: np.ndarray, weights: np.ndarray,
                  output: np.ndarray, lags: int | None = None) -> float:
    """HAC standard error of ``weights . (Theta_I @ output)`` for a batch fit.

    Parameters
    ----------
    p, f : array, shape (n, d)
        VSF positions (m) and forces (N) of the whole log.
    start, stop : int
        The segment ``[start, stop)``; rows ``start + 2 <= k < stop``.
    ts : float
        s.
    theta_I : array, shape (1 + 3d, d)
        The batch estimate.
    R_inv : array, shape (1 + 3d, 1 + 3d)
        ``(Psi^T Psi / N)^-1`` of the batch fit.
    weights : array, shape (1 + 3d,)
        The linear function of the parameters of the projected output.
    output : array, shape (d,)
        Projection of the force outputs (e.g. the unit normal).
    lags : int, optional
        Bartlett bandwidth in samples (default: ``max(3 + 2 * 25 ms / ts,
        4 (N / 100)^(2/9))``: the Tustin sum, the prefilter and Newey-West's
        rule).

    Returns
    -------
    float
        Standard error in the units of ``weights . theta``.
    """
    k0, k1 = int(start) + 2, int(stop)
    N = k1 - k0
    if N <= 0:
        return math.inf
    if lags is None:
        lags = int(max(3 + 2 * round(0.025 / ts), 4.0 * (N / 100.0) ** (2.0 / 9.0)))
    lags = max(0, min(int(lags), N - 1))
    u = (np.asarray(R_inv) @ np.asarray(weights, float)) / N  # (Psi^T Psi)^-1 w
    beta = np.asarray(theta_I) @ np.asarray(output, float)
    h = np.empty(N)
    for a in range(k0, k1, _CHUNK):
        b = min(k1, a + _CHUNK)
        psi, phi = tustin_rows(p, f, a, b, ts)
        e = phi @ np.asarray(output, float) - psi @ beta
        h[a - k0 : b - k0] = (psi @ u) * e
    var = float(h @ h)
    for lag in range(1, lags + 1):
        var += 2.0 * (1.0 - lag / (lags + 1.0)) * float(h[lag:] @ h[:-lag])
    return math.sqrt(max(var, 0.0))
