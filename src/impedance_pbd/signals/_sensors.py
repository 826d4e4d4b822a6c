"""Sensor models and calibration (thesis table 6.1, appendix D, (6.1))."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np

from impedance_pbd.defaults import TOOL_WEIGHT
from impedance_pbd.errors import InputError

__all__ = [
    "EncoderModel",
    "ForceSensorModel",
    "remove_tool_weight",
    "fit_torque_sensor_calibration",
    "motor_voltage",
    "TOTAL_RATIO",
]

TOTAL_RATIO = 66.0 * 101.5 / 31.5  # i_total = i_g * i_ct = 212.67 (table 6.1)


@dataclass(frozen=True)
class EncoderModel:
    """Incremental motor encoder seen from the link side.

    Attributes
    ----------
    counts_per_rev : float
        Encoder counts per motor revolution (2000, table 6.1).
    ratio : float
        Total transmission ratio motor/link (212.67, table 6.1).
    """

    counts_per_rev: float = 2000.0
    ratio: float = TOTAL_RATIO

    def __post_init__(self) -> None:
        if self.counts_per_rev <= 0 or self.ratio <= 0:
            raise InputError("encoder counts_per_rev and ratio must be > 0")

    @property
    def resolution(self) -> float:
        """Link-side angle of one count, rad (2 pi / (2000 * 212.67) = 14.8 urad)."""
        return 2.0 * math.pi / (self.counts_per_rev * self.ratio)

    def measure(self, theta: np.ndarray) -> np.ndarray:
        """Quantise link-side motor angles to whole counts (truncation toward -inf).

        Parameters
        ----------
        theta : array, shape (n_samples, n_joints), rad

        Returns
        -------
        array, same shape, rad
        """
        r = self.resolution
        return np.floor(np.asarray(theta) / r) * r


@dataclass(frozen=True)
class ForceSensorModel:
    """Additive white Gaussian noise and a constant bias on measured forces.

    Attributes
    ----------
    noise_std : float
        Standard deviation per axis, N.
    bias : tuple of 3 float
        Constant offset per axis, N.
    seed : int
        Seed of ``numpy.random.default_rng``.
    """

    noise_std: float = 0.0
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.noise_std < 0:
            raise InputError(f"force noise_std must be >= 0, got {self.noise_std}")

    def measure(self, force: np.ndarray) -> np.ndarray:
        """Return ``force + bias + noise``; ``force`` has shape (n_samples, 3), N."""
        force = np.asarray(force, dtype=float)
        rng = np.random.default_rng(self.seed)
        noise = rng.normal(0.0, self.noise_std, size=force.shape) if self.noise_std > 0 else 0.0
        return force + np.asarray(self.bias) + noise


def remove_tool_weight(
    sensor_force: np.ndarray,
    rotation: np.ndarray,
    tool_weight: float = TOOL_WEIGHT,
    gravity_direction: tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """Tool-weight compensation of appendix D.1 and mapping to the base frame.

    ``F_comp = F_s - R^T w_tool`` and ``f_base = R F_comp``, with
    ``w_tool = tool_weight * gravity_direction`` in the base frame.

    Parameters
    ----------
    sensor_force : array, shape (n_samples, 3)
        Forces in the sensor frame, N.
    rotation : array, shape (n_samples, 3, 3)
        Sensor-frame orientation ``R(q)`` in the base frame.
    tool_weight : float
        Weight of the tool and its plate, N (0.95 N in the thesis).
    gravity_direction : 3 floats
        Unit vector of gravity in the base frame (+Z for the laboratory arm's
        printed convention, docs/theory.md §3.3).

    Returns
    -------
    array, shape (n_samples, 3): compensated force in the base frame, N.
    """
    f = np.asarray(sensor_force, dtype=float)
    R = np.asarray(rotation, dtype=float)
    w = tool_weight * np.asarray(gravity_direction, dtype=float)
    comp = f - np.einsum("nji,j->ni", R, w)  # R^T w
    return np.einsum("nij,nj->ni", R, comp)


# Table D.1 with the torque columns in reverse order (docs/theory.md §5.6: as
# printed the torques are not linear in the hung mass; reversed they are).
_TABLE_D1_MASS = np.array([0.0, 0.05, 0.1, 0.2, 0.5, 1.0])  # kg
_TABLE_D1_T1 = np.array([2.0947, 1.4644, 1.0862, 0.9602, 0.8971, 0.8341])[::-1]  # Nm
_TABLE_D1_V1 = np.array([2.437, 2.441, 2.445, 2.453, 2.474, 2.515])  # V
_TABLE_D1_T2 = np.array([2.072, 1.4417, 1.0635, 0.9375, 0.8744, 0.8114])[::-1]  # Nm
_TABLE_D1_V2 = np.array([2.509, 2.506, 2.503, 2.497, 2.479, 2.451])  # V


@overload
def fit_torque_sensor_calibration(
    voltage: None = None, torque: None = None
) -> tuple[tuple[float, float], tuple[float, float]]: ...
@overload
def fit_torque_sensor_calibration(
    voltage: np.ndarray, torque: np.ndarray
) -> tuple[float, float]: ...
def fit_torque_sensor_calibration(
    voltage: np.ndarray | None = None, torque: np.ndarray | None = None
) -> tuple[float, float] | tuple[tuple[float, float], tuple[float, float]]:
    """Least-squares ``T = gain * V + bias`` for a joint-torque sensor (appendix D).

    Parameters
    ----------
    voltage, torque : array, shape (n,), optional
        Calibration pairs (V, N m).  When omitted, returns the fits of both
        sensors from table D.1 (torques reversed, docs/theory.md §5.6) as
        ``((gain1, bias1), (gain2, bias2))``.

    Returns
    -------
    (gain, bias) : N m/V, N m
    """
    if voltage is None and torque is None:
        return (fit_torque_sensor_calibration(_TABLE_D1_V1, _TABLE_D1_T1),
                fit_torque_sensor_calibration(_TABLE_D1_V2, _TABLE_D1_T2))
    v = np.asarray(voltage, dtype=float)
    t = np.asarray(torque, dtype=float)
    if v.shape != t.shape or v.ndim != 1 or len(v) < 2:
        raise InputError("calibration needs matching 1-D voltage and torque arrays of length >= 2")
    A = np.column_stack([v, np.ones_like(v)])
    (gain, bias), *_ = np.linalg.lstsq(A, t, rcond=None)
    return float(gain), float(bias)


def motor_voltage(
    motor_torque: np.ndarray,
    ratio: float = TOTAL_RATIO,
    torque_constant: float = 53.8e-3,
    amplifier_gain: float = 0.389,
) -> np.ndarray:
    """Amplifier input voltage for a link-side motor torque (6.1).

    ``V = tau_m / i_total / K_c / K_vc``; 0.2247 V per link-side N m with
    table 6.1.

    Parameters
    ----------
    motor_torque : array, N m (link side)
    ratio : float, total transmission ratio
    torque_constant : float, N m/A (53.8 mNm/A)
    amplifier_gain : float, A/V (0.389)

    Returns
    -------
    array, V
    """
    return np.asarray(motor_torque, dtype=float) / ratio / torque_constant / amplifier_gain
