"""Kalman/RTS velocity and acceleration for identification (issue 14, part 3).

Truth: analytic signals (a sum of sines and its derivatives), white noise of
known variance, and logs of the continuous local model (3.5) with known
K, B, M (benchmarks/kalman_benchmark.py), quantised to 0.01-0.1 mm with
0.05 N force noise.  Acceptance: lower error of the damping and inertia
estimates than the default (identify's Tustin differences).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

from impedance_pbd.errors import InputError
from impedance_pbd.perception import (
    EstimatorParams,
    identify,
    kalman_smooth,
    kalman_states,
    measurement_noise,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import kalman_benchmark as kb  # noqa: E402

TS = 1e-3
T = np.arange(0.0, 5.0, TS)
W = (2 * np.pi * 1.3, 2 * np.pi * 3.1)
A = (0.01, 0.004)
X = sum(a * np.sin(w * T) for a, w in zip(A, W, strict=True))
V = sum(a * w * np.cos(w * T) for a, w in zip(A, W, strict=True))
ACC = sum(-a * w**2 * np.sin(w * T) for a, w in zip(A, W, strict=True))
MID = slice(200, -200)


def _rms(e):
    return float(np.sqrt(np.mean(np.square(e))))


@pytest.mark.parametrize("quantum", [1e-5, 5e-5, 1e-4])
@pytest.mark.parametrize("order", [3, 4])
def test_smoother_beats_differences_on_quantised_positions(quantum, order):
    y = np.round(X / quantum) * quantum
    ks = kalman_states(y[:, None], TS, order)
    v_diff = np.gradient(y, TS)
    assert _rms(ks.velocity[MID, 0] - V[MID]) < 0.1 * _rms(v_diff[MID] - V[MID])
    a_diff = np.gradient(v_diff, TS)
    assert _rms(ks.acceleration[MID, 0] - ACC[MID]) < 0.05 * _rms(a_diff[MID] - ACC[MID])
    # and it follows the signal: position error below the quantisation noise
    assert _rms(ks.position[MID, 0] - X[MID]) < quantum / np.sqrt(12)


def test_measurement_noise_from_the_data():
    q = 5e-5
    assert measurement_noise(np.round(X / q) * q) == pytest.approx(q**2 / 12, rel=0.1)
    rng = np.random.default_rng(0)
    sigma = 2e-5
    assert measurement_noise(X + sigma * rng.standard_normal(X.size)) == pytest.approx(
        sigma**2, rel=0.1)


def test_smoother_is_exact_on_its_own_model():
    """A parabola (constant acceleration) with no noise: states exact for the CA model."""
    y = 0.3 + 0.02 * T + 0.5 * 0.7 * T**2
    s = kalman_smooth(y, TS, q=1e-6, r=1e-18, order=3)
    assert np.allclose(s[50:, 1], 0.02 + 0.7 * T[50:], atol=1e-7)
    assert np.allclose(s[50:, 2], 0.7, atol=1e-5)


@functools.cache
def _errors(quantum: float, seeds: int = 4):
    errs = {m: [] for m in kb.METHODS}
    for seed in range(seeds):
        est = kb.estimates(kb.model_log(quantum, 100 + seed))
        for m in kb.METHODS:
            errs[m].append((est[m][0] - kb.TRUTH["B"], est[m][1] - kb.TRUTH["M"]))
    return {m: np.sqrt(np.mean(np.square(e), axis=0)) for m, e in errs.items()}


@pytest.mark.parametrize("quantum", kb.QUANTA)
def test_kalman_damping_and_inertia_beat_the_default(quantum):
    e = _errors(quantum)
    tustin, pre, kal = e["tustin"], e["tustin + 50 Hz prefilter"], e["kalman"]
    assert kal[0] < tustin[0], f"damping: kalman {kal[0]:.3f} vs tustin {tustin[0]:.3f}"
    assert kal[1] < tustin[1], f"inertia: kalman {kal[1]:.4f} vs tustin {tustin[1]:.4f}"
    # against the prefiltered Tustin fit (the CLI's default) the inertia is better too,
    # the damping comparable (measured 1.0-1.35x over 12 seeds; README)
    assert kal[1] < pre[1]
    assert kal[0] < 2.0 * pre[0]
    # and absolute: within 1 % of B and 5 % of M
    assert kal[0] < 0.01 * kb.TRUTH["B"]
    assert kal[1] < 0.05 * kb.TRUTH["M"]


def test_default_unchanged_and_option_checked():
    log = kb.model_log(3e-5, 7)
    prm = EstimatorParams(sample_time=TS, axes=(2,))
    a, b = identify(log, prm).to_dict(), identify(log, prm, velocity="kalman").to_dict()
    for sa, sb in zip(a["segments"], b["segments"], strict=True):
        sb = dict(sb)
        sb.pop("kalman", None)
        assert set(sa) == set(sb)
        for k in sa:
            np.testing.assert_equal(sa[k], sb[k])
    with pytest.raises(InputError, match="velocity"):
        identify(log, prm, velocity="spline")


@pytest.mark.filterwarnings("ignore:Degrees of freedom:RuntimeWarning",
                            "ignore:invalid value:RuntimeWarning")
def test_benchmark_writes_its_figures_as_json(tmp_path, monkeypatch, capsys):
    """``kalman_benchmark.py --json PATH`` (issue 11): one JSON object of numbers."""
    import json

    path = tmp_path / "kalman.json"
    monkeypatch.setattr(sys, "argv", ["kalman_benchmark.py", "--seeds", "1", "--out",
                                      str(tmp_path / "k.png"), "--json", str(path)])
    kb.main()
    out = json.loads(path.read_text("utf-8"))
    assert out["seeds"] == 1 and out["truth"] == kb.TRUTH
    assert set(out["quanta"]) == {f"{q:g}" for q in kb.QUANTA}
    for row in out["quanta"].values():
        for m in kb.METHODS:
            r = row[m]
            # one seed: the RMS error is the magnitude of the one error
            assert r["B_rms"] == pytest.approx(abs(r["B_bias"]), rel=1e-12)
            assert r["M_rms"] == pytest.approx(abs(r["M_bias"]), rel=1e-12)
            assert r["B_std"] is None and r["M_std"] is None
        # the Kalman estimates within 1 % of B and 5 % of M of the known model (3.5)
        assert row["kalman"]["B_rms"] < 0.01 * kb.TRUTH["B"]
        assert row["kalman"]["M_rms"] < 0.05 * kb.TRUTH["M"]
        d = row["paired_abs_B_error_kalman_minus_prefiltered"]["mean"]
        assert d == pytest.approx(row["kalman"]["B_rms"]
                                  - row["tustin + 50 Hz prefilter"]["B_rms"], abs=1e-12)
    assert "RMS error over 1 seeds" in capsys.readouterr().out
