"""The recursive friction estimator (issue 14: "recursive and batch forms").

:func:`friction_recursive` is the exponentially forgetting recursive least
squares of ``mu`` and ``b_t`` over the same regressors as the batch fit
(regularised sign term ``f_n v_t / sqrt(|v_t|^2 + v_eps^2)`` and ``v_t``).
Truth: a constructed law with known ``mu``, ``b_t`` (noisy, quantised), the
batch least squares over the same samples (without forgetting the recursion's
last value *is* the batch solution), and a step in ``mu`` that the forgetting
must follow within a few half-lives.
"""

from __future__ import annotations

import numpy as np
import pytest

from impedance_pbd.perception import friction_batch, friction_recursive

TS = 1e-3
EPS = 1e-3
N = np.array([0.0, 0.0, 1.0])


def _law(mu: np.ndarray, b_t: float, seconds: float = 8.0, seed: int = 4):
    """A tip sliding in x and y on a horizontal surface with the regularised Coulomb law."""
    t = np.arange(0.0, seconds, TS)
    pos = np.column_stack([0.03 * np.sin(2 * np.pi * 0.4 * t) + 0.01 * np.sin(2 * np.pi * 1.3 * t),
                           0.02 * np.cos(2 * np.pi * 0.7 * t), np.full_like(t, -0.001)])
    v = np.gradient(pos, TS, axis=0)
    vt = v * np.array([1.0, 1.0, 0.0])
    sp = np.linalg.norm(vt, axis=1)
    fn = 5.0 + 2.0 * np.sin(2 * np.pi * 0.9 * t)
    f = (mu[:, None] * fn[:, None] * vt / np.sqrt(sp**2 + EPS**2)[:, None] + b_t * vt
         - fn[:, None] * N)
    rng = np.random.default_rng(seed)
    f = f + rng.normal(0.0, 0.05, f.shape)  # force noise, N
    pos_q = np.round(pos / 1e-5) * 1e-5  # 0.01 mm quantisation
    return t, pos_q, f, v


def test_without_forgetting_the_recursion_ends_at_the_batch_fit():
    t, pos, f, v = _law(np.full(8000, 0.35), 1.5)
    batch = friction_batch(pos, f, N, TS, v_eps=EPS, velocity=v)
    track = friction_recursive(pos, f, N, TS, half_life=np.inf, v_eps=EPS, velocity=v)
    assert track.mu[-1] == pytest.approx(batch.mu, rel=1e-9)
    assert track.b_t[-1] == pytest.approx(batch.b_t, rel=1e-9)
    assert abs(batch.mu - 0.35) < 0.005 and abs(batch.b_t - 1.5) < 0.1  # the truth
    assert int(track.sliding.sum()) == batch.n_sliding
    # the recursion's standard error shrinks as the samples accumulate
    ok = np.isfinite(track.mu_sigma)
    assert track.mu_sigma[ok][-1] < 0.2 * track.mu_sigma[ok][100]


def test_forgetting_follows_a_step_in_mu():
    t = np.arange(0.0, 8.0, TS)
    mu = np.where(t < 4.0, 0.2, 0.5)
    _, pos, f, v = _law(mu, 0.0)
    track = friction_recursive(pos, f, N, TS, half_life=0.5, v_eps=EPS, velocity=v)
    before = (t > 3.0) & (t < 4.0) & np.isfinite(track.mu)
    after = (t > 7.0) & np.isfinite(track.mu)
    assert np.max(np.abs(track.mu[before] - 0.2)) < 0.02
    assert np.max(np.abs(track.mu[after] - 0.5)) < 0.02
    # the batch fit over the whole log is a mixture of the two
    batch = friction_batch(pos, f, N, TS, v_eps=EPS, velocity=v)
    assert 0.25 < batch.mu < 0.45
