"""Tustin regression (3.8)-(3.18), virtual soft finger (3.6)-(3.7), formulas of 2.4-2.6."""

import numpy as np
import pytest

from impedance_pbd.errors import InputError
from impedance_pbd.perception import (
    EstimatorParams,
    join_theta_I,
    model_output,
    parse_axes,
    regressor,
    regressor_I,
    split_theta_I,
    theta_from_theta_I,
    theta_I_from_theta,
    tustin_block,
    tustin_matrix,
    tustin_matrix_inverse,
    virtual_soft_finger,
)
from impedance_pbd.perception._uncertainty import (
    forgetting_distance,
    functional_uncertainty,
    mismatch_measure,
    parameter_uncertainty,
    rls_update,
)

TS = 1e-3


@pytest.mark.parametrize("d", [1, 2, 3])
def test_tustin_matrix_closed_form_inverse(d):
    # docs/theory.md §2.3: T^-1 = blockdiag(1/4, T_1^-1 kron I)
    T = tustin_matrix(d, TS)
    assert T.shape == (1 + 3 * d, 1 + 3 * d)
    np.testing.assert_allclose(tustin_matrix_inverse(d, TS) @ T, np.eye(1 + 3 * d), atol=1e-12)


def test_L_blocks_match_explicit_formulas():
    # thesis (3.11)-(3.12): L1 = K + 2B/Ts + 4M/Ts^2, L2 = 2K - 8M/Ts^2, L3 = K - 2B/Ts + 4M/Ts^2
    rng = np.random.default_rng(1)
    K, B, M = rng.standard_normal((3, 2, 2))
    L = np.kron(tustin_block(TS), np.eye(2)) @ np.vstack([K, B, M])
    np.testing.assert_allclose(L[0:2], K + 2 * B / TS + 4 * M / TS**2)
    np.testing.assert_allclose(L[2:4], 2 * K - 8 * M / TS**2)
    np.testing.assert_allclose(L[4:6], K - 2 * B / TS + 4 * M / TS**2)


def test_bilinear_transfer_function_identity():
    # (3.9)-(3.10): (L1 + L2 z^-1 + L3 z^-2)/(1 + z^-1)^2 = K + B s + M s^2
    # with s = 2/Ts (1 - z^-1)/(1 + z^-1)
    k, b, m = 700.0, 10.0, 0.3
    L1, L2, L3 = tustin_block(TS) @ np.array([k, b, m])
    for w in [1.0, 30.0, 500.0]:
        zi = np.exp(-1j * w * TS)
        s = 2 / TS * (1 - zi) / (1 + zi)
        lhs = (L1 + L2 * zi + L3 * zi**2) / (1 + zi) ** 2
        assert abs(lhs - (k + b * s + m * s**2)) < 1e-9 * abs(k + b * s + m * s**2)


def test_psi_I_equals_T_transpose_psi_and_outputs_agree():
    # docs/theory.md §2.3 NOTE: psi_I = T^T psi and Theta^T psi = Theta_I^T psi_I
    rng = np.random.default_rng(2)
    p0, p1, p2 = rng.standard_normal((3, 3))
    psi = regressor(p0, p1, p2)
    psi_I = regressor_I(p0, p1, p2, TS)
    np.testing.assert_allclose(psi_I, tustin_matrix(3, TS).T @ psi, rtol=1e-12)
    theta_I = rng.standard_normal((10, 3))
    theta = theta_from_theta_I(theta_I, TS)
    np.testing.assert_allclose(theta.T @ psi, theta_I.T @ psi_I, rtol=1e-9)


def test_recovery_formulas_of_spec():
    # docs/theory.md §2.3: c^T = th0/4, K^T = (Th1+Th2+Th3)/4, B^T = Ts(Th1-Th3)/4,
    # M^T = Ts^2(Th1-Th2+Th3)/16
    rng = np.random.default_rng(3)
    d = 2
    theta = rng.standard_normal((7, d)) * 1e4
    th0, t1, t2, t3 = theta[0], theta[1:3], theta[3:5], theta[5:7]
    c, K, B, M = split_theta_I(theta_I_from_theta(theta, TS))
    np.testing.assert_allclose(c, th0 / 4)
    np.testing.assert_allclose(K, (t1 + t2 + t3) / 4)
    np.testing.assert_allclose(B, TS * (t1 - t3) / 4)
    np.testing.assert_allclose(M, TS**2 * (t1 - t2 + t3) / 16)
    np.testing.assert_allclose(join_theta_I(c, K, B, M), theta_I_from_theta(theta, TS))


def test_model_output():
    f = np.array([[1.0, 2.0], [3.0, 5.0], [7.0, 11.0]])
    np.testing.assert_allclose(model_output(f[2], f[1], f[0]), f[2] + 2 * f[1] + f[0])  # (3.14)


def test_vsf_equals_scipy_tustin_filter_and_statics():
    # independent oracle: scipy's IIR filter of the Tustin transfer function of (3.6),
    # dp(z)/f(z) = (1 + z^-1) / ((2 B_v/T_s + K_v) - (2 B_v/T_s - K_v) z^-1), started at
    # the static deflection dp[0] = f[0]/K_v (lfilter divides by the leading denominator
    # coefficient, so y[0] = x[0]/b + zi)
    from scipy.signal import lfilter

    rng = np.random.default_rng(4)
    f = rng.standard_normal((500, 2))
    a, b = 2 * 10.0 / TS - 700.0, 2 * 10.0 / TS + 700.0
    zi = (f[0] / 700.0 - f[0] / b)[None, :]
    want = lfilter([1.0, 1.0], [b, -a], f, axis=0, zi=zi)[0]
    np.testing.assert_allclose(virtual_soft_finger(f, 700.0, 10.0, TS), want, rtol=1e-12,
                               atol=1e-15)
    # constant force: static deflection f/K_v (3.6)
    dp = virtual_soft_finger(np.full((50, 1), 7.0), 700.0, 10.0, TS)
    np.testing.assert_allclose(dp, 0.01, rtol=1e-12)


def test_vsf_step_response_matches_first_order_ode():
    # (3.6): f = Kv dp + Bv dp' with a force step: dp = f/Kv (1 - exp(-t Kv/Bv)), tau = 14.3 ms
    n = 200
    f = np.zeros((n, 1))
    f[1:] = 10.0
    dp = virtual_soft_finger(f, 700.0, 10.0, TS)[:, 0]
    t = np.arange(n) * TS
    # the Tustin response to a step at t = 0.5 Ts (force averaged over the first interval)
    exact = np.where(t > 0, 10.0 / 700.0 * (1 - np.exp(-(t - 0.5 * TS) * 70.0)), 0.0)
    assert np.max(np.abs(dp - exact)) < 2e-3 * 10.0 / 700.0


def test_forgetting_and_rls_sums():
    # (3.32): du = min(Ts/T_H, |dp|/X_H)
    assert forgetting_distance([0.0, 0.0], [0.0, 1e-5], 0.02, 1.0, TS) == pytest.approx(5e-4)
    assert forgetting_distance([0.0, 0.0], [0.0, 1e-3], 0.02, 1.0, TS) == pytest.approx(1e-3)
    # (3.30)-(3.35): weights sum W_k = 1 - prod(r) -> F tends to 1 for phi = 1
    R, Q, F = np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1))
    rs = 2.0 ** -np.full(3000, 1e-3)
    for r in rs:
        R, Q, F = rls_update(R, Q, F, np.ones(1), np.ones(1), r)
    assert F[0, 0] == pytest.approx(1 - np.prod(rs), rel=1e-12)
    assert F[0, 0] == pytest.approx(1 - 2.0**-3, rel=1e-9)


def test_uncertainty_formulas_are_kronecker_consistent():
    # (3.29)/docs/theory.md §2.5: sigma_rb = sqrt(A [S kron R^-1]_ii), i = r + n b;
    # (3.40) Pi = S kron R^-1
    rng = np.random.default_rng(5)
    n, d, A = 7, 2, 0.5
    X = rng.standard_normal((50, n))
    R = X.T @ X / 50
    Y = rng.standard_normal((50, d))
    S = Y.T @ Y / 50
    Rinv = np.linalg.inv(R)
    Pi = np.kron(S, Rinv)
    sig = parameter_uncertainty(np.diag(Rinv), np.diag(S), A)
    np.testing.assert_allclose(sig.T.ravel(), np.sqrt(A * np.diag(Pi)))
    G = rng.standard_normal((n, d))
    g = G.T.ravel()
    assert functional_uncertainty(G, S, Rinv, A) == pytest.approx(np.sqrt(A * g @ Pi @ g))
    # (3.39)-(3.41): e = phi~^T S^-1 phi~ / (A psi^T R^-1 psi)
    psi = rng.standard_normal(n)
    th = rng.standard_normal((n, d))
    phi = rng.standard_normal(d)
    res = phi - th.T @ psi
    e = mismatch_measure(phi, psi, th, R, S, A)
    assert e == pytest.approx(res @ np.linalg.solve(S, res) / (A * psi @ Rinv @ psi))
    # and (I kron psi^T) Pi (I kron psi) = (psi^T R^-1 psi) S
    Ip = np.kron(np.eye(d), psi[None, :])
    np.testing.assert_allclose(Ip @ Pi @ Ip.T, (psi @ Rinv @ psi) * S, rtol=1e-10)


def test_params_validation_names_the_field():
    with pytest.raises(InputError, match="EstimatorParams.K_v"):
        EstimatorParams(K_v=-1.0)
    with pytest.raises(InputError, match="EstimatorParams.A"):
        EstimatorParams(A=0.0)
    with pytest.raises(InputError, match="EstimatorParams.detector"):
        EstimatorParams(detector="magic")
    with pytest.raises(InputError, match="EstimatorParams.axes"):
        EstimatorParams(axes="xq")
    with pytest.raises(InputError, match="EstimatorParams.axes"):
        EstimatorParams(axes=(0, 0))
    with pytest.raises(InputError, match="noise_floor"):
        EstimatorParams(noise_floor=1.0, force_threshold=0.5)
    assert parse_axes("zx") == (0, 2)
    assert EstimatorParams(axes="xy").axes == (0, 1)
    assert EstimatorParams().axes == (0, 2)  # thesis experiments: x and z
    sim = EstimatorParams.simulation()
    # docs/theory.md §6.1
    assert (sim.axes, sim.A, sim.U, sim.detector) == ((0, 1), 0.1, 0.1, "model")
