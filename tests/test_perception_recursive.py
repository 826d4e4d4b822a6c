"""Recursive estimator: known truth, oracle, streaming = batch, memory, robustness."""

import numpy as np
import pytest

from impedance_pbd.errors import InputError
from impedance_pbd.perception import (
    EstimatorParams,
    PlaneContactScenario,
    RecursiveEstimator,
    batch_estimate,
    join_theta_I,
    regressor_I,
    run_recursive,
    theta_from_theta_I,
    virtual_soft_finger,
)
from impedance_pbd.perception._oracle import recursive_reference

TS = 1e-3


def _multisine_positions(n, d, rng, base=(0.40, 0.45, 0.30)):
    t = np.arange(n) * TS
    p = np.zeros((n, 3))
    p[:] = base
    for j in range(d):
        for _ in range(4):
            a = rng.uniform(2e-3, 8e-3)
            f = rng.uniform(0.3, 4.0)
            ph = rng.uniform(0, 2 * np.pi)
            p[:, j] += a * np.sin(2 * np.pi * f * t + ph)
    return t, p


def _true_theta_I():
    # physical f = c + K p + B p' + M p'' (3.5); Theta_I rows = transposes (3.18)
    c = np.array([3.0, -300.0])
    K = np.array([[150.0, 20.0], [20.0, 650.0]])
    B = np.array([[4.0, 0.5], [0.5, 9.0]])
    M = np.array([[0.2, 0.0], [0.0, 0.4]])
    return c, K, B, M, join_theta_I(c, K.T, B.T, M.T)


def _true_theta_I_d(d):
    c, K, B, M, _ = _true_theta_I()
    if d == 1:
        c, K, B, M = c[1:], K[1:, 1:], B[1:, 1:], M[1:, 1:]
    elif d == 3:
        c = np.array([3.0, -300.0, 40.0])
        K = np.array([[150.0, 20.0, 5.0], [20.0, 650.0, -10.0], [5.0, -10.0, 400.0]])
        B = np.diag([4.0, 9.0, 6.0]) + 0.3
        M = np.diag([0.2, 0.4, 0.3])
    return c, K, B, M, join_theta_I(c, K.T, B.T, M.T)


@pytest.mark.parametrize("axes_name", ["xy", "z", "xyz"])
def test_exact_discrete_model_recovers_theta(axes_name):
    # forces generated exactly by the discrete model (3.13) from a persistently exciting
    # (VSF) position: Theta recovered to 1e-6 relative (recursive and batch), d = 1, 2, 3
    rng = np.random.default_rng(10)
    n = 6000
    axes = ["xyz".index(a) for a in axes_name]
    d = len(axes)
    t, p3 = _multisine_positions(n, 3, rng)
    p = p3[:, axes]
    c, K, B, M, theta_I = _true_theta_I_d(d)
    phi = np.full((n, d), np.nan)
    for k in range(2, n):
        phi[k] = theta_I.T @ regressor_I(p[k], p[k - 1], p[k - 2], TS)
    f = np.zeros((n, d))
    f[0] = c + K @ p[0]
    f[1] = c + K @ p[1]
    for k in range(2, n):
        f[k] = phi[k] - 2 * f[k - 1] - f[k - 2]  # (3.14) solved for f_k
    # remove the homogeneous solution (-1)^k (a + b k), which (3.14) maps to zero
    sgn = (-1.0) ** np.arange(n)
    for j in range(d):
        b_, a_ = np.polyfit(np.arange(n), sgn * f[:, j], 1)
        f[:, j] -= sgn * (a_ + b_ * np.arange(n))
    assert np.abs(f).max() < 400.0  # a physically sensible force
    # the estimator adds the VSF to the real position: give it p_r = p - dp_v
    pr = p - virtual_soft_finger(f, 700.0, 10.0, TS)
    pos = np.full((n, 3), 0.3)
    pos[:, axes] = pr
    force = np.zeros((n, 3))
    force[:, axes] = f
    prm = EstimatorParams(axes=axes_name, force_threshold=1e6)  # no contact changes: no resets
    res = run_recursive(t, pos, force, prm)
    theta_true = theta_from_theta_I(theta_I, TS)
    assert res.theta_I.shape == (n, 1 + 3 * d, d)
    for est in (res.theta_I[-1], batch_estimate(pos, force, prm).theta_I):
        err = np.linalg.norm(theta_from_theta_I(est, TS) - theta_true) / np.linalg.norm(theta_true)
        assert err < 1e-6
        # and every physical block to 1e-6 of its size
        for blk in (slice(0, 1), slice(1, 1 + d), slice(1 + d, 1 + 2 * d),
                    slice(1 + 2 * d, 1 + 3 * d)):
            assert np.max(np.abs(est[blk] - theta_I[blk])) <= 1e-6 * np.max(np.abs(theta_I[blk]))
    assert not res.discontinuities


def test_continuous_model_recovers_K_and_B_within_tustin_error():
    # forces sampled from the continuous model (3.5): K and B within the Tustin error
    # (relative (w Ts)^2/12 ~ 1e-4 for w <= 2 pi 4 Hz)
    rng = np.random.default_rng(11)
    n = 8000
    t = np.arange(n) * TS
    c, K, B, M, _ = _true_theta_I()
    p = np.zeros((n, 2))
    v = np.zeros((n, 2))
    a = np.zeros((n, 2))
    for j in range(2):
        for _ in range(4):
            amp, fr, ph = rng.uniform(2e-3, 8e-3), rng.uniform(0.3, 4.0), rng.uniform(0, 6.28)
            w = 2 * np.pi * fr
            p[:, j] += amp * np.sin(w * t + ph)
            v[:, j] += amp * w * np.cos(w * t + ph)
            a[:, j] -= amp * w**2 * np.sin(w * t + ph)
    p += [0.4, 0.45]
    f = c + p @ K.T + v @ B.T + a @ M.T
    pr = p - virtual_soft_finger(f, 700.0, 10.0, TS)
    pos = np.column_stack([pr, np.full(n, 0.3)])
    force = np.column_stack([f, np.zeros(n)])
    prm = EstimatorParams(axes="xy", force_threshold=1e6)
    res = run_recursive(t, pos, force, prm)
    bat = batch_estimate(pos, force, prm)
    for Kest, Best in ((res.K[-1], res.B[-1]), (bat.K, bat.B)):
        np.testing.assert_allclose(Kest, K.T, atol=1e-3 * np.abs(K).max())
        np.testing.assert_allclose(Best, B.T, atol=2e-3 * np.abs(B).max())


def _wall(noise=0.0, duration=4.0, **kw):
    sc = PlaneContactScenario(contact_start=1.0, contact_end=3.0, duration=duration,
                              force_noise=noise, position_noise=1e-5 if noise else 0.0, **kw)
    return sc.log_arrays()


@pytest.mark.parametrize("detector,noise,rel", [("model", 0.0, 0.0), ("threshold", 0.05, 0.0),
                                                ("model", 0.05, 0.0), ("model", 0.0, 1e-9)])
def test_compiled_kernel_matches_plain_reference(detector, noise, rel):
    t, pos, force = _wall(noise)
    prm = EstimatorParams.simulation(detector=detector, A=0.5, residual_floor_relative=rel)
    res = run_recursive(t, pos, force, prm)
    ref = recursive_reference(t, pos, force, prm)
    assert [(d.onset_index, d.detection_index, d.kind) for d in res.discontinuities] == ref[
        "events"
    ]
    assert res.discontinuities, "the scenario has contact"
    np.testing.assert_array_equal(res.kappa, ref["kappa"])
    np.testing.assert_array_equal(res.contact, ref["contact"])
    np.testing.assert_array_equal(res.position, ref["position"])
    # compare away from the ill-conditioned first samples after (re)starts
    ok = np.ones(len(t), bool)
    # resets: every detection, and (threshold detector) every threshold crossing
    crossings = (np.flatnonzero(np.diff(np.asarray(res.contact, int)) != 0) + 1).tolist()
    for k0 in [0] + [d.detection_index for d in res.discontinuities] + crossings:
        ok[k0 : k0 + 500] = False  # post-reset transient, R ill-conditioned (docs/theory.md §2.7)
    # sigma depends on S = F - Q^T R^-1 Q, a difference of nearly equal numbers on noise-free
    # data, so it agrees to fewer digits than Theta
    for key, tol in (("theta_I", 1e-6), ("sigma_I", 1e-3)):
        a, b = getattr(res, key)[ok], ref[key][ok]
        scale = np.abs(b) + ref["sigma_I"][ok]
        assert np.max(np.abs(a - b) / scale) < tol, key
    e_a, e_b = res.e[ok], ref["e"][ok]
    np.testing.assert_array_equal(np.isnan(e_a), np.isnan(e_b))
    m = ~np.isnan(e_b)
    np.testing.assert_allclose(e_a[m], e_b[m], rtol=1e-2, atol=1e-9)  # e uses S too
    np.testing.assert_allclose(res.phi_hat[ok], ref["phi_hat"][ok], rtol=1e-7, atol=1e-7)


def test_step_run_and_chunks_are_bit_identical():
    t, pos, force = _wall(0.05, duration=2.5)
    prm = EstimatorParams.simulation(A=0.5)
    whole = run_recursive(t, pos, force, prm)
    est = RecursiveEstimator(prm)
    steps = [est.step(t[k], pos[k], force[k]) for k in range(len(t))]
    np.testing.assert_array_equal(np.array([s.theta_I for s in steps]), whole.theta_I)
    np.testing.assert_array_equal(np.array([s.sigma_I for s in steps]), whole.sigma_I)
    np.testing.assert_array_equal(np.array([s.e for s in steps]), whole.e)
    np.testing.assert_array_equal(np.array([s.phi_hat for s in steps]), whole.phi_hat)
    assert est.discontinuities == whole.discontinuities
    assert sum(len(s.discontinuities) for s in steps) == len(whole.discontinuities)
    # chunks of unequal length, decimated: equal to the decimated whole-array run
    est2 = RecursiveEstimator(prm)
    parts = [est2.run(t[a:b], pos[a:b], force[a:b], decimation=7)
             for a, b in [(0, 1), (1, 333), (333, 1500), (1500, len(t))]]
    idx = np.concatenate([p.index for p in parts])
    np.testing.assert_array_equal(idx, np.arange(0, len(t), 7))
    np.testing.assert_array_equal(np.concatenate([p.theta_I for p in parts]), whole.theta_I[::7])
    np.testing.assert_array_equal(np.concatenate([p.e for p in parts]), whole.e[::7])
    assert est2.discontinuities == whole.discontinuities


def test_memory_is_bounded_by_the_kappa_window():
    prm = EstimatorParams.simulation(max_kappa_window=2.0)
    sc = PlaneContactScenario(periodic=True, duration=5.0, contact_start=1.0, contact_end=3.5)
    est = RecursiveEstimator(prm)
    before = est.memory_bytes
    n_chunk = 5000
    for c in range(6):  # 30 s in chunks, outputs decimated away
        t = (np.arange(n_chunk) + c * n_chunk) * TS
        pos, force = sc.signals(t, c * n_chunk)
        out = est.run(t, pos, force, decimation=n_chunk)
        assert len(out.t) == 1
    assert est.memory_bytes == before
    n, d = prm.n_regressors, prm.n_axes
    assert before < 8 * 2000 * (n * d + n * n + d * d + 2) + 10_000  # 2 s window only
    # one contact per 5 s cycle was found (gain and loss)
    assert len(est.discontinuities) == 12


def test_non_persistent_excitation_stays_finite_with_growing_uncertainty():
    # single-frequency motion: acceleration collinear with position (docs/theory.md §2.3 NOTE)
    n = 6000
    t = np.arange(n) * TS
    pos = np.zeros((n, 3))
    pos[:, 0] = 0.4 + 0.01 * np.sin(2 * np.pi * 1.0 * t)
    pos[:, 1] = 0.45 + 0.004 * np.sin(2 * np.pi * 1.0 * t + 0.5)
    k = 500.0
    force = np.zeros((n, 3))
    force[:, 1] = -k * (0.46 - pos[:, 1])
    prm = EstimatorParams(axes="xy", force_threshold=1e6)
    single = run_recursive(t, pos, force, prm)
    assert np.all(np.isfinite(single.theta_I[2:]))
    assert np.all(np.isfinite(single.sigma_I[2:]))
    # the same with rich (multi-sine) motion
    pos2 = pos.copy()
    pos2[:, 0] += 0.004 * np.sin(2 * np.pi * 2.7 * t + 1.0)
    pos2[:, 1] += 0.002 * np.sin(2 * np.pi * 3.3 * t + 2.0) + 0.002 * np.sin(2 * np.pi * 0.4 * t)
    force2 = np.zeros((n, 3))
    force2[:, 1] = -k * (0.46 - pos2[:, 1])
    rich = run_recursive(t, pos2, force2, prm)
    ratio = single.sigma_I[-1] / rich.sigma_I[-1]
    assert np.max(ratio) > 1e3  # unexcited directions: very large uncertainty
    # damped least squares (docs/theory.md §7 item 4) also stays finite
    damped = run_recursive(t, pos, force, prm.replace(damping=1e-6))
    assert np.all(np.isfinite(damped.theta_I[2:]))


def test_negligible_damping_does_not_change_persistently_exciting_results():
    t, pos, force = _wall(0.05)
    prm = EstimatorParams.simulation(A=0.5)
    a = run_recursive(t, pos, force, prm)
    b = run_recursive(t, pos, force, prm.replace(damping=1e-12))
    assert a.discontinuities == b.discontinuities
    k = int(2.5 / TS)
    np.testing.assert_allclose(b.theta_I[k], a.theta_I[k], rtol=1e-4, atol=1e-6)


def test_step_and_run_validate_input():
    est = RecursiveEstimator(EstimatorParams())
    with pytest.raises(InputError, match="position"):
        est.step(0.0, [0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="force"):
        est.step(0.0, [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0])
    est.step(0.0, np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match="uniform sampling"):
        est.step(0.005, np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match="decimation"):
        est.run(np.arange(3) * TS, np.zeros((3, 3)), np.zeros((3, 3)), decimation=0)
    with pytest.raises(InputError, match="position"):
        RecursiveEstimator().run(np.arange(3) * TS, np.zeros((3, 2)), np.zeros((3, 3)))


def test_outputs_have_documented_shapes():
    t, pos, force = _wall(duration=1.0)
    res = run_recursive(t, pos, force, EstimatorParams.simulation(), decimation=10)
    m = len(range(0, len(t), 10))
    assert res.theta_I.shape == res.sigma_I.shape == (m, 7, 2)
    assert res.c.shape == (m, 2) and res.K.shape == res.B.shape == res.M.shape == (m, 2, 2)
    assert res.phi.shape == res.phi_hat.shape == res.position.shape == (m, 2)
    cols = res.columns()
    assert list(cols)[:4] == ["t", "k", "c_x", "c_y"]
    assert "K_xy" in cols and "sigma_M_yy" in cols and "phi_hat_y" in cols
    assert all(len(v) == m for v in cols.values())
