"""Butterworth filtering and rate changes (docs/theory.md §5.4)."""

from __future__ import annotations

import numpy as np
from scipy import signal

from impedance_pbd.errors import InputError

__all__ = ["butter_lowpass", "downsample", "hold_upsample"]


def butter_lowpass(
    x: np.ndarray,
    cutoff: float,
    sample_rate: float,
    order: int = 2,
    zero_phase: bool = True,
) -> np.ndarray:
    """Low-pass a time series with a Butterworth filter.

    Parameters
    ----------
    x : array, shape (n_samples,) or (n_samples, n_dims)
        Signal, filtered along axis 0.
    cutoff : float
        Cut-off frequency, Hz (the -3 dB point of one pass; with ``zero_phase``
        the forward-backward pass makes it the -6 dB point, docs/theory.md §5.4).
    sample_rate : float
        Sampling rate, Hz.
    order : int
        Filter order (2 for the thesis's replay positions, 1 for forces, 4 for
        identification).
    zero_phase : bool
        ``True``: ``scipy.signal.sosfiltfilt`` (MATLAB's filtfilt, used for the
        replay signals); ``False``: causal ``sosfilt`` started at rest on the
        first sample (a real-time filter).

    Returns
    -------
    array, same shape as ``x``
    """
    x = np.asarray(x, dtype=float)
    nyq = 0.5 * sample_rate
    if not (0.0 < cutoff < nyq):
        raise InputError(f"cut-off {cutoff} Hz must lie in (0, {nyq}) Hz for {sample_rate} Hz")
    if order < 1:
        raise InputError(f"filter order must be >= 1, got {order}")
    sos = signal.butter(order, cutoff / nyq, btype="low", output="sos")
    if zero_phase:
        padlen = min(3 * (2 * len(sos) + 1), x.shape[0] - 1)
        return signal.sosfiltfilt(sos, x, axis=0, padlen=padlen)
    zi = signal.sosfilt_zi(sos)
    zi = zi.reshape(zi.shape + (1,) * (x.ndim - 1)) * x[:1]
    y, _ = signal.sosfilt(sos, x, axis=0, zi=zi)
    return y


def downsample(x: np.ndarray, factor: int) -> np.ndarray:
    """Keep every ``factor``-th sample (the thesis's downsampling by 10, docs/theory.md §5.4).

    Parameters
    ----------
    x : array, shape (n_samples, ...)
    factor : int, >= 1

    Returns
    -------
    array, shape (ceil(n_samples / factor), ...)
    """
    if factor < 1:
        raise InputError(f"downsampling factor must be >= 1, got {factor}")
    return np.asarray(x)[::factor]


def hold_upsample(x: np.ndarray, factor: int, n_samples: int) -> np.ndarray:
    """Zero-order-hold reconstruction of a downsampled signal.

    Parameters
    ----------
    x : array, shape (m, ...)
        Samples at the low rate.
    factor : int
        Ratio of the rates.
    n_samples : int
        Length of the reconstructed signal at the high rate.

    Returns
    -------
    array, shape (n_samples, ...)
    """
    idx = np.minimum(np.arange(n_samples) // factor, len(x) - 1)
    return np.asarray(x)[idx]
