"""Identification that is right, or says why not (issue 7).

Known truth from the synthetic plane-contact generator (an independent
closed-form model, not the estimator) and from MuJoCo (tests/mujoco_probe.py):
unexcited directions, the normal from the excited stiffness, plausibility
warnings, release boundaries, calibrated intervals, one identification for
every command.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from impedance_pbd.cli import main
from impedance_pbd.logs import DemonstrationLog, write_log
from impedance_pbd.perception import EstimatorParams, data_axes, identify
from impedance_pbd.perception._synthetic import PlaneContactScenario
from impedance_pbd.pipeline import load_task, plan_from_log, with_force_sign
from impedance_pbd.pipeline._run import identify_log, prefilter

K_V = 700.0


def _log(sc: PlaneContactScenario, ts: float = 1e-3) -> DemonstrationLog:
    t, pos, f = sc.log_arrays(ts)
    return DemonstrationLog(t=t, position=pos, force=f, source="synthetic")


def _press(noise: float = 0.05, stiffness: float = 2000.0, **kw) -> PlaneContactScenario:
    # a pure press: no tangential motion during contact, white F/T noise on every axis
    base = dict(normal=(0, 0, 1), tangent=(1, 0, 0), surface_point=(0.4, 0.1, -0.45),
                stiffness=stiffness, damping=20.0, mean_penetration=3.0 / stiffness,
                penetration_amplitude=1.5 / stiffness, wipe_amplitude=0.0,
                free_motion_amplitude=0.0, force_noise=noise, seed=3)
    base.update(kw)
    return PlaneContactScenario(**base)


def test_noise_on_an_unexcited_direction_does_not_become_the_normal():
    # before: the tangential noise fitted the finger itself (K_xx = K_v = 700.00) and the
    # SVD chose it, 67-70 deg off; the true K_zz is below K_v
    log = _log(_press())
    ident = identify(prefilter(log, 50.0), EstimatorParams())
    (s,) = ident.contact_segments
    assert math.degrees(math.acos(min(1.0, abs(s.normal[2])))) < 2.0
    kt = 2000.0 * K_V / (2000.0 + K_V)
    assert s.apparent_stiffness == pytest.approx(kt, rel=0.02)
    assert s.apparent_stiffness < K_V
    # x is reported as unexcited, and said so
    un = s.quality["unexcited_directions"]
    assert len(un) == 1 and abs(un[0][0]) > 0.99
    assert any("not excited" in w for w in ident.warnings)
    assert s.quality["normal_force_angle_deg"] < 2.0


def test_sliding_at_constant_depth_takes_the_normal_from_the_force():
    # no motion along the normal at all: the stiffness along it is not in the data
    sc = _press(noise=0.0, penetration_amplitude=0.0, wipe_amplitude=0.04)
    full = _log(sc)
    keep = (full.t > 3.0) & (full.t < 7.0)  # after the press-in, before the lift-off
    log = DemonstrationLog(t=full.t[keep] - full.t[keep][0], position=full.position[keep],
                           force=full.force[keep], source="slide")
    ident = identify(log, EstimatorParams())
    (s,) = ident.contact_segments
    assert s.apparent_stiffness is None and s.environment_stiffness is None
    assert abs(s.normal[2]) > 0.999
    assert any("did not excite the normal" in w for w in ident.warnings)


@pytest.mark.parametrize("stiffness", [300.0, 5e4])
def test_inverted_force_sign_is_loud(stiffness):
    # an F/T sensor's reaction logged as-is: negative stiffness (soft) or above K_v (stiff),
    # and the tip approached moving along the "outward" normal
    log = with_force_sign(_log(_press(noise=0.02, stiffness=stiffness,
                                      free_motion_amplitude=None)), -1)
    ident = identify(prefilter(log, 50.0), EstimatorParams())
    text = " ".join(ident.warnings)
    assert "--force-sign -1" in text
    assert ("negative stiffness" in text) or ("at or above the virtual finger" in text)
    good = identify(prefilter(with_force_sign(log, -1), 50.0), EstimatorParams())
    assert "--force-sign" not in " ".join(good.warnings)


def test_release_onset_before_detection_and_free_motion_is_free():
    sc = _press(noise=0.0, free_motion_amplitude=None)
    ident = identify(_log(sc), EstimatorParams())
    gain, loss = ident.discontinuities
    assert loss.kind == "release" and loss.onset_index < loss.detection_index
    free_after = ident.segments[-1]
    assert not free_after.in_contact
    b = free_after.batch
    # c = 0 and K = 0 within their uncertainty (the estimator was reset at the release)
    assert np.all(np.abs(b.c) <= b.sigma_c + 1e-9)
    assert np.all(np.abs(b.K) <= b.sigma_K + 1e-9)
    rec = ident.recursive
    after = rec.t > loss.detection_time + 0.5
    assert np.all(np.abs(rec.c[after]) <= rec.sigma_c[after])
    # no contact fit carried over (before: K_zz = 13 N/m after the 0.5 N crossing); what
    # is left is the round-off of the few near-zero force samples after the reset
    assert np.all(np.abs(rec.K[after]) < 1e-3 * ident.contact_segments[0].apparent_stiffness)


def test_model_detector_keeps_one_contact_one_segment():
    # noise-free sliding: excitation changes (press, slide at constant depth), the
    # environment does not
    sc = _press(noise=0.0, wipe_amplitude=0.04, stiffness=1500.0, free_motion_amplitude=None)
    ident = identify(_log(sc), EstimatorParams(detector="model", residual_floor_relative=1e-9))
    assert len(ident.contact_segments) == 1
    t = sc.log_arrays(1e-3)[0]
    ((c0, c1),) = sc.contact_intervals(t)
    s = ident.contact_segments[0]
    assert abs(s.start_time - t[c0]) < 0.03 and abs(s.end_time - t[c1]) < 0.03


def _coverage_set(n_logs: int = 24):
    rng = np.random.default_rng(2026)
    out = []
    for i in range(n_logs):
        k = float(10 ** rng.uniform(2.0, 4.3))  # 100 - 20 000 N/m
        noise = float(rng.uniform(0.01, 0.2))
        tilt = math.radians(rng.uniform(0.0, 30.0))
        n = np.array((math.sin(tilt), 0.0, math.cos(tilt)))
        sc = PlaneContactScenario(
            normal=tuple(n), tangent=(math.cos(tilt), 0.0, -math.sin(tilt)),
            surface_point=(0.4, 0.1, -0.45), stiffness=k, damping=0.04 * math.sqrt(k),
            mean_penetration=min(0.03, 6.0 / k), penetration_amplitude=min(0.015, 3.0 / k),
            force_noise=noise, position_noise=float(rng.choice([0.0, 1e-5, 5e-5])),
            duration=8.0, contact_start=2.0, contact_end=6.0, seed=i)
        ident = identify(prefilter(_log(sc), 50.0), EstimatorParams())
        (s,) = ident.contact_segments
        # the identified surface point's distance from the true plane, along its normal
        dist = float((s.surface_point - np.array((0.4, 0.1, -0.45))) @ n)
        out.append((s, k * K_V / (k + K_V), dist))
    return out


def test_intervals_hold_the_truth_at_their_rate():
    # claim: the 95 % intervals of k_app and of the surface position along the normal
    # cover the truth at >= 90 % of logs; intervals three times too narrow would not (the
    # test fails for a 3x over-confident estimate)
    cases = _coverage_set()
    hit = shrunk = hit_s = shrunk_s = 0
    for s, k_true, dist in cases:
        lo, hi = s.quality["apparent_stiffness_interval"]
        c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        hit += lo <= k_true <= hi
        shrunk += abs(k_true - c) <= h / 3
        slo, shi = s.quality["surface_offset_interval"]
        hs = 0.5 * (shi - slo)
        hit_s += abs(dist) <= hs
        shrunk_s += abs(dist) <= hs / 3
    n = len(cases)
    assert hit / n >= 0.9 and hit_s / n >= 0.9
    assert shrunk / n < 0.9 and shrunk_s / n < 0.9
    assert all(abs(d) < 1e-3 for _, _, d in cases)


def test_data_axes():
    t = np.arange(1000) * 1e-3
    pos = np.zeros((1000, 3))
    pos[:, 0] = 0.05 * t
    f = np.zeros((1000, 3))
    f[:, 2] = -5.0 * t
    assert data_axes(pos, f) == (0, 2)
    pos[:, 1] = 0.01 * np.sin(t)
    assert data_axes(pos, f) == (0, 1, 2)


def test_identify_and_plan_agree_on_the_demo_log(tmp_path):
    from impedance_pbd.pipeline._demonstrate import demonstrate

    task = load_task("wipe-laboratory")
    log = demonstrate(task).log
    a = identify_log(task, log)
    b, _plan = plan_from_log(task, log)
    assert [(s.start_index, s.end_index) for s in a.segments] == [
        (s.start_index, s.end_index) for s in b.segments]
    path = tmp_path / "demo.csv"
    write_log(log, path)
    out = tmp_path / "id"
    assert main(["identify", str(path), "--out", str(out), "--scenario", "wipe-laboratory",
                 "--no-figures"]) == 0
    doc = json.loads((out / "identification.json").read_text())
    cs = [s for s in doc["segments"] if s["in_contact"]]
    assert len(cs) == len(b.contact_segments)
    for j, s in zip(cs, b.contact_segments, strict=True):
        assert j["start_index"] == s.start_index
        if s.apparent_stiffness is not None:
            assert j["apparent_stiffness"] == pytest.approx(s.apparent_stiffness, rel=1e-9)
            np.testing.assert_allclose(j["normal"], s.normal, atol=1e-9)
    # recursive.csv: undefined values are empty fields, never nan or inf
    text = (out / "recursive.csv").read_text()
    assert "nan" not in text.lower() and "inf" not in text.lower()
    assert ",," in text


def test_plan_runs_at_the_log_rate(tmp_path):
    # a 500 Hz log with plan's defaults: no Python-API hint, a 100 Hz plan
    log = _log(_press(noise=0.02, free_motion_amplitude=None), ts=2e-3)
    ident, plan = plan_from_log(load_task("wipe-laboratory"), log)
    assert ident.sample_time == pytest.approx(2e-3)
    assert plan.sample_time == pytest.approx(0.01)


def test_stuck_tip_and_stick_slip_stay_one_contact_with_the_right_normal():
    # MuJoCo's exact Coulomb friction (mu = 0.4): while the tip is stuck the tangential
    # direction is held by static friction, so the finger alone sets its stiffness
    # (K_xx = K_v, above the normal's); the model test also fires at stick -> slip.  One
    # contact, the normal along the force, not the stiffest direction.
    mp = pytest.importorskip("mujoco_probe")
    log, truth = mp.case("friction")
    ident = identify(log, EstimatorParams(sample_time=log.sample_time, detector="model"))
    (s,) = ident.contact_segments
    assert math.degrees(math.acos(min(1.0, abs(float(s.normal @ truth.normal))))) < 2.0
    assert abs(s.start_time - truth.contact_start) < 0.03
    assert abs(s.end_time - truth.contact_end) < 0.03
    assert ident.merged_discontinuities  # the stick -> slip detection, merged
    k_true = truth.stiffness * K_V / (truth.stiffness + K_V)
    assert s.apparent_stiffness == pytest.approx(k_true, rel=0.02)


@pytest.mark.parametrize("name", ["press_flat", "slide_flat", "tilted", "soft", "stiff",
                                  "noisy"])
def test_model_detector_one_segment_per_mujoco_contact(name):
    mp = pytest.importorskip("mujoco_probe")
    log, truth = mp.case(name)
    ident = identify(log, EstimatorParams(sample_time=log.sample_time, detector="model"))
    (s,) = ident.contact_segments
    assert abs(s.start_time - truth.contact_start) < 0.03
    assert abs(s.end_time - truth.contact_end) < 0.03


def test_noise_free_interval_does_not_collapse():
    # noise-free data: the residual is the Tustin model's own approximation error (< 1 mN);
    # the interval stays wide enough to hold the truth and is never zero
    log = _log(_press(noise=0.0, free_motion_amplitude=None))
    (s,) = identify(log, EstimatorParams()).contact_segments
    lo, hi = s.quality["apparent_stiffness_interval"]
    assert hi > lo
    assert lo <= 2000.0 * K_V / (2000.0 + K_V) <= hi
    slo, shi = s.quality["surface_offset_interval"]
    assert shi - slo > 1e-7 and slo <= -0.45 <= shi
