"""Identification on known environments: docs/theory.md §2.11 wall, detectors, soft and tilted
surfaces, Hunt-Crossley vs Kelvin-Voigt, environment stiffness, design (F.2)-(F.4)."""

from types import SimpleNamespace

import numpy as np
import pytest

from impedance_pbd._io import to_jsonable
from impedance_pbd.errors import InputError
from impedance_pbd.perception import (
    EstimatorParams,
    PlaneContactScenario,
    contact_normal,
    environment_stiffness,
    identify,
    replay_setpoint,
    stiffness_design,
    surface_point,
)

TS = 1e-3
Y_E = 0.49497  # docs/theory.md §6.1 Table 5.1
K_E, B_E, K_V, B_V = 5e4, 25.0, 700.0, 10.0


def _log(sc, t_end=None):
    t, pos, force = sc.log_arrays(TS, t_end)
    return SimpleNamespace(t=t, position=pos, force=force, source="synthetic"), sc, t


def _u_distance_time(du, k0, U):
    """Time (s) from sample k0 until the forgetting distance reaches U (3.36)."""
    c = np.cumsum(np.nan_to_num(du[k0 + 1 :]))
    return (int(np.searchsorted(c, U)) + 1) * TS


@pytest.fixture(scope="module")
def wall():
    # docs/theory.md §2.11 NOTE / 6.1: Kelvin-Voigt wall k_E = 5e4 N/m, b_E = 25 N s/m at y_E,
    # VSF 700/10
    sc = PlaneContactScenario(surface_point=(0.42426, Y_E, 0.25980), normal=(0, 1, 0),
                              stiffness=K_E, damping=B_E)
    log, sc, t = _log(sc)
    # x, y; A = 0.1; U = 0.1; model mismatch (docs/theory.md §6.1)
    prm = EstimatorParams.simulation()
    return identify(log, prm), sc, t


def test_apparent_stiffness_closed_form():
    # docs/theory.md §6.4 row 1: k_E K_v / (k_E + K_v) = 690.335 (thesis rounds to 690.35)
    assert K_E * K_V / (K_E + K_V) == pytest.approx(690.335, abs=1e-3)


def test_synthetic_wall_batch_estimates(wall):
    ident, sc, t = wall
    seg = [s for s in ident.segments if s.in_contact]
    assert len(seg) == 1
    b = seg[0].batch
    # docs/theory.md §2.11 NOTE: batch K_yy = 690.3 N/m (series value), within 1.5 %
    assert b.K[1, 1] == pytest.approx(690.3, rel=0.015)
    # c_y / K_yy = -y_E within 1 mm (docs/theory.md §6.1: |c_y/K_yy| ~ 0.495 m)
    assert b.c[1] / b.K[1, 1] == pytest.approx(-Y_E, abs=1e-3)
    # B_yy ~ 9.7 N s/m, within 15 % of B_v
    assert abs(b.B[1, 1] - 9.7) < 0.15 * B_V
    # series damping (b_E K_v^2 + B_v k_E^2)/(k_E + K_v)^2 = 9.73 N s/m (derived)
    assert b.B[1, 1] == pytest.approx((B_E * K_V**2 + B_V * K_E**2) / (K_E + K_V) ** 2, rel=0.01)
    # f_x = 0: the x column is exactly zero (docs/theory.md §6.1: K_xx, K_yx exactly 0) and K_xy ~ 0
    assert np.all(b.K[:, 0] == 0.0) and np.all(b.B[:, 0] == 0.0)
    assert abs(b.K[0, 1]) < 0.01 * b.K[1, 1]
    # surface point and normal (F.2)
    np.testing.assert_allclose(np.abs(seg[0].normal), [0, 1, 0], atol=1e-3)
    assert seg[0].surface_point[1] == pytest.approx(Y_E, abs=1e-3)
    assert seg[0].apparent_stiffness == pytest.approx(690.3, rel=0.015)


def test_synthetic_wall_model_mismatch_detections(wall):
    ident, sc, t = wall
    (c0, c1), = sc.contact_intervals(t)
    d = ident.discontinuities
    assert [x.kind for x in d] == ["model", "model"]
    du = ident.recursive.du
    U = ident.params.U
    for disc, k_true in zip(d, (c0 - 1, c1), strict=True):
        # onset (kappa_c, last sample of the old condition) within 50 ms of the true instant
        assert abs(disc.onset_time - t[k_true]) <= 0.05
        # detection no later than the U-distance + 50 ms
        assert disc.detection_time - t[k_true] <= _u_distance_time(du, k_true, U) + 0.05
        assert disc.detection_index > disc.onset_index
        # the decision rule (3.41): e > 1 at every instant kappa_c + 1 .. k_c, with
        # kappa_c the referential instant (3.36) of k_c
        rec = ident.recursive
        assert rec.kappa[disc.detection_index] == disc.onset_index
        assert np.all(rec.e[disc.onset_index + 1 : disc.detection_index + 1] > 1.0)
        assert not rec.e[disc.onset_index] > 1.0
    # free phases: bias and stiffness ~0 (docs/theory.md §6.1)
    free = [s for s in ident.segments if not s.in_contact]
    assert len(free) == 2
    for s in free:
        assert np.all(np.abs(s.batch.K) < 1e-6) and np.all(np.abs(s.batch.c) < 1e-6)


def test_two_detectors_agree_on_clean_data(wall):
    ident, sc, t = wall
    log, _, _ = _log(sc)
    thr = identify(log, EstimatorParams.simulation(detector="threshold"))
    assert [x.kind for x in thr.discontinuities] == ["contact", "release"]
    for a, b in zip(ident.discontinuities, thr.discontinuities, strict=True):
        assert abs(a.onset_index - b.onset_index) <= 2
    assert [(s.start_index, s.end_index) for s in ident.segments] == [
        (s.start_index, s.end_index) for s in thr.segments
    ]


def _soft(noise):
    # sponge-like surface (App. F.2): k_E = 100 N/m, slow approach
    sc = PlaneContactScenario(
        normal=(0, 0, 1), tangent=(1, 0, 0), surface_point=(0.4, 0.2, -0.5), stiffness=100.0,
        damping=2.0, mean_penetration=0.03, penetration_amplitude=0.015, lift=0.03,
        transition_time=1.5, contact_start=5.0, contact_end=15.0, duration=20.0,
        wipe_amplitude=0.02, free_motion_amplitude=0.0, force_noise=noise,
        position_noise=1e-5 if noise else 0.0, seed=7)
    return _log(sc)


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_soft_surface_contact_interval_starts_where_contact_began(noise):
    log, sc, t = _soft(noise)
    (c0, c1), = sc.contact_intervals(t)
    ident = identify(log, EstimatorParams())  # thesis experiments: x, z, threshold 0.5 N
    gain, loss = ident.discontinuities
    assert (gain.kind, loss.kind) == ("contact", "release")
    # the 0.5 N threshold is reached long after contact began ...
    assert gain.detection_time - t[c0] > 0.2
    # a release is confirmed when the force is back at its no-contact level, always after
    # its onset (the last sample above that level)
    assert loss.detection_index == loss.onset_index + 1
    # ... the reported interval starts / ends where the force left / regained its floor; on
    # noise-free data that level is the 2.5 mN minimum (0.005 x threshold), which the sponge
    # (87.5 N/m in series with the VSF, slow lift-off) reaches within 30 ms of the true end
    tol = 0.03 if noise == 0.0 else 0.06
    assert abs(gain.onset_time - t[c0 - 1]) <= tol + 1e-12
    assert abs(loss.onset_time - t[c1]) <= tol + 1e-12
    seg = ident.contact_segments
    assert len(seg) == 1 and seg[0].start_index == gain.onset_index + 1
    # series of the sponge and the VSF: 100*700/800 = 87.5 N/m; environment 100 N/m
    s = seg[0]
    assert s.apparent_stiffness == pytest.approx(87.5, rel=0.01)
    assert s.environment_stiffness == pytest.approx(100.0, rel=0.02)
    assert s.environment_stiffness_uncertainty < 0.05 * 100.0
    lo, hi = s.environment_stiffness_interval
    assert lo < s.environment_stiffness < hi < np.inf


def test_stiff_surface_environment_stiffness_is_poorly_determined():
    sc = PlaneContactScenario(stiffness=K_E, damping=B_E, force_noise=0.05, position_noise=1e-5)
    log, sc, t = _log(sc)
    s = identify(log, EstimatorParams.simulation(A=0.5)).contact_segments[0]
    k_app = s.apparent_stiffness
    a_lo, a_hi = s.quality["apparent_stiffness_interval"]
    rel_app = (a_hi - a_lo) / (2 * k_app)
    # a 1 % error of k_app near K_v moves k_E by K_v / (K_v - k_app) ~ 70 times as much:
    # the interval of k_E must say so (closed form of k_E = k_app K_v / (K_v - k_app))
    assert k_app == pytest.approx(K_E * K_V / (K_E + K_V), rel=0.015)
    lo, hi = s.environment_stiffness_interval
    amplification = K_V / (K_V - k_app)
    assert hi == np.inf or hi / lo > 1.0 + 0.9 * 2 * amplification * rel_app
    # ... and it holds the truth
    assert lo <= K_E <= hi


def test_environment_stiffness_formula():
    # k_app = k_E K_v/(k_E + K_v)  <=>  k_E = k_app K_v/(K_v - k_app)
    k_app = 100.0 * 700.0 / 800.0
    kE, sig, (lo, hi) = environment_stiffness(k_app, 1.0, 700.0)
    assert kE == pytest.approx(100.0)
    assert sig == pytest.approx(700.0**2 / (700.0 - k_app) ** 2)
    assert lo == pytest.approx((k_app - 1) * 700 / (700 - k_app + 1))
    kE, sig, (lo, hi) = environment_stiffness(695.0, 10.0, 700.0)
    assert np.isfinite(kE) and sig == np.inf and hi == np.inf
    kE, sig, _ = environment_stiffness(710.0, 1.0, 700.0)
    assert kE == np.inf and sig == np.inf


def test_tilted_plane_normal_and_location():
    # plane tilted by 30 degrees in the x-z plane: normal within 1 degree, location within 1 mm
    a = np.radians(30.0)
    n = np.array([np.sin(a), 0.0, np.cos(a)])
    x_s = np.array([0.45, 0.1, -0.45])
    sc = PlaneContactScenario(normal=tuple(n), tangent=(np.cos(a), 0.0, -np.sin(a)),
                              surface_point=tuple(x_s), stiffness=5e3, damping=10.0,
                              mean_penetration=1e-3, penetration_amplitude=6e-4,
                              force_noise=0.05, position_noise=1e-5, seed=3)
    log, sc, t = _log(sc)
    for det in ("threshold", "model"):
        ident = identify(log, EstimatorParams(detector=det))
        (s,) = ident.contact_segments
        assert np.degrees(np.arccos(min(1.0, s.normal @ n))) < 1.0  # outward normal
        assert abs(s.normal @ (s.surface_point - x_s)) < 1e-3
        assert s.surface_offset == pytest.approx(n @ x_s, abs=1e-3)
        # F.3 with the estimated normal
        Kx = s.stiffness_design
        assert s.normal @ Kx @ s.normal == pytest.approx(200.0)
        assert np.trace(Kx) == pytest.approx(200.0 + 2 * 2000.0)


def test_hunt_crossley_fit_is_finite_and_more_uncertain_than_kelvin_voigt():
    # same local stiffness 2000 N/m at the mean penetration 3 mm: dF/dd = 1.5 K d^0.5
    out = {}
    for model in ("kelvin-voigt", "hunt-crossley"):
        hc = model == "hunt-crossley"
        k = 2000.0 / (1.5 * np.sqrt(3e-3)) if hc else 2000.0
        b = 20.0 / 3e-3**1.5 if hc else 20.0  # same damping b d^n at the mean
        sc = PlaneContactScenario(normal=(0, 0, 1), tangent=(1, 0, 0),
                                  surface_point=(0.4, 0.1, -0.45), model=model, exponent=1.5,
                                  stiffness=k, damping=b, mean_penetration=3e-3,
                                  penetration_amplitude=2.4e-3)
        log, sc, t = _log(sc)
        ident = identify(log, EstimatorParams())
        (s,) = ident.contact_segments
        rec = ident.recursive
        m = (rec.t > s.start_time + 1.0) & (rec.t < s.end_time - 0.3)
        assert not np.any(np.isnan(rec.theta_I[2:])) and not np.any(np.isnan(rec.sigma_I[2:]))
        assert np.all(np.isfinite(s.batch.theta_I)) and np.all(np.isfinite(s.batch.sigma_I))
        out[model] = (s.batch.sigma_K[1, 1], np.median(rec.sigma_K[m, 1, 1]))
    assert out["hunt-crossley"][0] > 10 * out["kelvin-voigt"][0]
    assert out["hunt-crossley"][1] > 10 * out["kelvin-voigt"][1]


def test_contact_normal_uses_theta_I_layout_with_friction():
    # docs/theory.md §2.10: with Coulomb friction f = k (n + mu t) n^T p; the Theta_I K block is its
    # transpose and its first left singular vector is exactly n
    n = np.array([0.6, 0.8])
    tg = np.array([0.8, -0.6])
    K_phys = 700.0 * np.outer(n + 0.3 * tg, n)
    u1, s, U = contact_normal(K_phys.T)
    assert abs(abs(u1 @ n) - 1.0) < 1e-12
    assert s[1] == pytest.approx(0.0, abs=1e-9)


def test_surface_point_is_the_c_over_K_check():
    # axis-aligned normal, no cross terms: the point is -c_n/K_nn (thesis 5.1, 6.2)
    K = np.diag([0.0, 690.0])
    c = np.array([0.0, -690.0 * Y_E])
    pt, off = surface_point(c, K, np.array([0.0, 1.0]), np.array([0.3, 0.2]))
    np.testing.assert_allclose(pt, [0.3, Y_E])
    assert off == pytest.approx(Y_E)


def test_stiffness_design_and_replay_setpoint():
    n = np.array([0.0, 0.0, 1.0])
    Kx = stiffness_design(n, 200.0, 2000.0)  # (F.3)
    np.testing.assert_allclose(Kx, np.diag([2000.0, 2000.0, 200.0]))
    m = np.array([1.0, 2.0, 2.0]) / 3.0
    Km = stiffness_design(m)
    w, v = np.linalg.eigh(Km)
    np.testing.assert_allclose(w, [200.0, 2000.0, 2000.0])
    assert abs(abs(v[:, 0] @ m) - 1.0) < 1e-12
    # (F.4): pressing with 10 N on a floor (outward normal +z): setpoint 5 cm inside
    x = np.array([[0.4, 0.0, -0.45], [0.41, 0.0, -0.45]])
    f = np.array([[1.0, 0.0, -10.0], [2.0, 0.0, -10.0]])
    xr = replay_setpoint(x, f, n, 200.0)
    np.testing.assert_allclose(xr, x + np.array([[0, 0, -0.05], [0, 0, -0.05]]))
    # only the direction of the normal matters: a non-unit one is normalised, a zero one
    # (or a non-finite one) is refused
    np.testing.assert_allclose(stiffness_design(np.array([0.0, 0.0, 2.0])), Kx)
    with pytest.raises(InputError):
        stiffness_design(np.array([0.0, 0.0, 0.0]))
    with pytest.raises(InputError):
        replay_setpoint(x, f, n, -1.0)
    # the faded offset of a plan's ramp: half the offset at w = 0.5, none at w = 0
    xw = replay_setpoint(x, f, n, 200.0, weight=np.array([0.5, 0.0]))
    np.testing.assert_allclose(xw, x + np.array([[0, 0, -0.025], [0, 0, 0.0]]))
    with pytest.raises(InputError):
        replay_setpoint(x, f, n, 200.0, weight=np.array([1.0]))


def test_identification_to_dict_is_json_ready(wall):
    import json

    ident, _, _ = wall
    d = to_jsonable(ident.to_dict())
    text = json.dumps(d)
    assert "NaN" not in text
    assert d["axes"] == "xy"
    assert d["parameter_names"][:3] == ["c_x", "c_y", "K_xx"]
    seg = d["segments"][1]
    assert seg["in_contact"] and len(seg["batch"]["K"]) == 2
    assert len(seg["stiffness_design"]) == 3 and seg["normal"][1] == pytest.approx(1, abs=1e-3)
    assert d["discontinuities"][0]["kind"] == "model"


def test_identify_validates_input():
    t = np.arange(5) * TS
    log = SimpleNamespace(t=t, position=np.zeros((5, 3)), force=np.zeros((5, 3)), source="f.csv")
    with pytest.raises(InputError, match="f.csv: expected at least 9 samples"):
        identify(log, EstimatorParams())
    log = SimpleNamespace(t=np.arange(20) * 2e-3, position=np.zeros((20, 3)),
                          force=np.zeros((20, 3)), source="g.csv")
    # the sample time comes from the log, whatever params say
    assert identify(log, EstimatorParams()).sample_time == pytest.approx(2e-3)
    with pytest.raises(InputError, match="k_f"):
        identify(log, EstimatorParams(sample_time=2e-3), k_f=0.0)
    with pytest.raises(InputError, match="DemonstrationLog"):
        identify(object())
