"""Signal processing and sensor models (docs/theory.md §5.3-5.6, table 6.1, appendix D)."""

import numpy as np
import pytest
from scipy import signal

from impedance_pbd import InputError
from impedance_pbd.signals import (
    EncoderModel,
    ForceSensorModel,
    butter_lowpass,
    derivative,
    downsample,
    fit_torque_sensor_calibration,
    hold_upsample,
    motor_voltage,
    moving_average_velocity,
    remove_tool_weight,
)


def test_moving_average_velocity_is_mean_of_backward_differences():
    # thesis (6.2): v(j) = 1/n sum_{i<n} vbar(j-i) = (q(j) - q(j-n)) / (n dT)
    rng = np.random.default_rng(1)
    q = np.cumsum(rng.normal(size=(200, 2)), axis=0)
    dt, n = 1e-3, 10
    v = moving_average_velocity(q, dt, n)
    vbar = np.diff(q, axis=0) / dt
    j = 150
    np.testing.assert_allclose(v[j], vbar[j - n:j].mean(axis=0), rtol=1e-12)


def test_moving_average_velocity_exact_on_ramp():
    t = np.arange(100) * 1e-3
    q = 0.3 * t
    np.testing.assert_allclose(moving_average_velocity(q, 1e-3, 10)[10:], 0.3, rtol=1e-9)


def test_zero_phase_filter_has_no_lag_and_doubles_attenuation():
    fs, fc = 1000.0, 20.0
    t = np.arange(4000) / fs
    x = np.sin(2 * np.pi * 2.0 * t)
    y = butter_lowpass(x, fc, fs, order=2, zero_phase=True)
    # far below cut-off: no phase lag and unit gain
    np.testing.assert_allclose(y[500:-500], x[500:-500], atol=2e-3)
    # at the cut-off the forward-backward pass gives |H|^2 = 1/2 (-6 dB)
    xc = np.sin(2 * np.pi * fc * t)
    yc = butter_lowpass(xc, fc, fs, order=2, zero_phase=True)
    gain = np.std(yc[1000:-1000]) / np.std(xc[1000:-1000])
    assert gain == pytest.approx(0.5, rel=0.02)


def test_causal_filter_matches_scipy_lfilter():
    fs = 1000.0
    rng = np.random.default_rng(3)
    x = rng.normal(size=500)
    b, a = signal.butter(4, 50 / 500)
    zi = signal.lfilter_zi(b, a) * x[0]
    ref, _ = signal.lfilter(b, a, x, zi=zi)
    np.testing.assert_allclose(butter_lowpass(x, 50.0, fs, order=4, zero_phase=False), ref,
                               atol=1e-10)


def test_filter_rejects_bad_cutoff():
    with pytest.raises(InputError):
        butter_lowpass(np.zeros(100), 600.0, 1000.0)


def test_downsample_and_hold_roundtrip():
    x = np.arange(35.0)
    d = downsample(x, 10)
    np.testing.assert_array_equal(d, [0, 10, 20, 30])
    up = hold_upsample(d, 10, 35)
    np.testing.assert_array_equal(up[:10], 0)
    np.testing.assert_array_equal(up[30:], 30)


def test_derivative_of_quadratic():
    t = np.arange(50) * 0.01
    np.testing.assert_allclose(derivative(t**2, 0.01)[1:-1], 2 * t[1:-1], rtol=1e-9)


def test_encoder_resolution_from_table_6_1():
    enc = EncoderModel()
    assert enc.ratio == pytest.approx(212.67, abs=5e-3)  # table 6.1
    assert enc.resolution == pytest.approx(2 * np.pi / (2000 * 212.67), rel=1e-4)
    theta = np.linspace(-1, 1, 1001)[:, None]
    m = enc.measure(theta)
    assert np.all(np.abs(m - theta) <= enc.resolution)
    assert np.allclose(np.round(m / enc.resolution), m / enc.resolution)


def test_force_sensor_noise_is_seeded_and_has_requested_statistics():
    f = np.zeros((20000, 3))
    s = ForceSensorModel(noise_std=0.1, bias=(0.2, 0.0, -0.1), seed=7)
    a, b = s.measure(f), s.measure(f)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a.mean(axis=0), [0.2, 0.0, -0.1], atol=5e-3)
    np.testing.assert_allclose(a.std(axis=0), 0.1, rtol=0.03)


def test_tool_weight_removal_recovers_contact_force():
    # appendix D.1: F_s = R^T (f_contact + w_tool) is what the sensor sees
    rng = np.random.default_rng(0)
    from scipy.spatial.transform import Rotation

    R = Rotation.random(5, random_state=2).as_matrix()
    f = rng.normal(size=(5, 3))
    w = 0.95 * np.array([0, 0, 1.0])
    fs = np.einsum("nji,nj->ni", R, f + w)
    np.testing.assert_allclose(remove_tool_weight(fs, R), f, atol=1e-12)


def test_torque_sensor_calibration_table_d1():
    # docs/theory.md §5.6: reversed torque columns give T1 = 16.289 V1 - 38.862,
    # T2 = -21.687 V2 + 55.219
    (g1, b1), (g2, b2) = fit_torque_sensor_calibration()
    assert g1 == pytest.approx(16.289, abs=1e-3)
    assert b1 == pytest.approx(-38.862, abs=1e-3)
    assert g2 == pytest.approx(-21.687, abs=1e-3)
    assert b2 == pytest.approx(55.219, abs=1e-3)


def test_motor_voltage_per_newton_metre():
    # docs/theory.md §5.5: 0.2247 V per link-side N m with table 6.1
    assert motor_voltage(1.0) == pytest.approx(0.2247, abs=1e-4)
