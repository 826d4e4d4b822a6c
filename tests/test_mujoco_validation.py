"""Independent validation on contact logs from MuJoCo (issue 7).

The logs and their truth come from ``tests/mujoco_probe.py`` (a physics engine
that is not this project; truth measured on MuJoCo itself, see that module).
Two groups of tests:

* harness checks (``test_harness_*``): the simulated set is what it claims to
  be -- the calibrated stiffness matches the one implied by solref/solimp, the
  normal law is linear, friction is exact Coulomb, the log follows the
  project's sign convention, the noise is what was asked for, generation is
  deterministic.  These test the harness, not this project's code.
* acceptance (issue 7, "Independent validation inside the test suite"), run
  through the public API -- ``identify`` with the log's sample time, and the
  plan path ``plan_from_log(load_task("wipe-laboratory"), log)``: one contact
  segment per physical contact; start / end within 30 ms of MuJoCo's first /
  last non-zero contact force; normal within 2 deg; surface within 1 mm along
  the true normal; apparent stiffness within 2 % of ``K K_v / (K + K_v)``;
  environment stiffness within 5 % where ``K < 2 K_v``, else its reported
  interval holds the truth.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_probe as mp  # noqa: E402

from impedance_pbd.perception import EstimatorParams, identify  # noqa: E402
from impedance_pbd.pipeline import load_task, plan_from_log  # noqa: E402

CASE_NAMES = tuple(mp.CASES)
PATHS = ("identify", "plan")

BOUNDARY_TOL = 0.030  # s
NORMAL_TOL_DEG = 2.0
SURFACE_TOL = 1e-3  # m
K_APP_REL_TOL = 0.02
K_E_REL_TOL = 0.05


@functools.cache
def _run(name: str, path: str):
    """(identification, plan or None) of a case through one public path (cached)."""
    log, _ = mp.case(name)
    if path == "identify":
        return identify(log, EstimatorParams(sample_time=log.sample_time)), None
    return plan_from_log(load_task("wipe-laboratory"), log)


def _contacts(name: str, path: str):
    ident, _ = _run(name, path)
    segs = ident.contact_segments
    assert segs, f"{name}/{path}: no contact segment identified"
    return ident, segs


def _angle_deg(a, b) -> float:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


# --------------------------------------------------------------------- harness
@pytest.mark.parametrize("name", CASE_NAMES)
def test_harness_calibration_matches_solref(name):
    """MuJoCo's quasi-static stiffness is the one solref/solimp/mass imply (and linear)."""
    _, truth = mp.case(name)
    spec = mp.CASES[name]
    cal = truth.calibration
    assert truth.stiffness == pytest.approx(truth.nominal_stiffness, rel=0.03)
    assert truth.nominal_stiffness == pytest.approx(spec.stiffness, rel=1e-9)
    # static law linear and through the origin: the five (depth, force) points on one line
    assert cal["max_residual"] < 1e-4 * max(cal["forces"])
    assert abs(cal["intercept"]) < 1e-4 * max(cal["forces"])
    assert min(cal["depths"]) > 0


@pytest.mark.parametrize("name", ["press_flat", "slide_flat", "tilted", "soft", "stiff",
                                  "friction"])
def test_harness_normal_law_is_linear(name):
    """Along the normal, f = K p + B p' + M p'' holds with the calibrated K, in contact."""
    log, truth = mp.case(name)
    h = log.sample_time
    n = truth.normal
    depth = truth.surface_offset - log.position @ n
    fn = -(log.force @ n)  # normal force on the probe
    v = np.gradient(depth, h)
    a = np.gradient(v, h)
    sel = fn > 1.0
    A = np.column_stack([depth[sel], v[sel], a[sel], np.ones(sel.sum())])
    theta, *_ = np.linalg.lstsq(A, fn[sel], rcond=None)
    residual = fn[sel] - A @ theta
    assert theta[0] == pytest.approx(truth.stiffness, rel=0.005)
    assert np.abs(residual).max() < 0.01 * fn.max()


@pytest.mark.parametrize("name", CASE_NAMES)
def test_harness_friction_is_coulomb(name):
    """Frictionless cases have no tangential force; 'friction' is exact Coulomb when sliding."""
    log, truth = mp.case(name)
    if truth.force_noise:
        pytest.skip("noise added to the force")
    n = truth.normal
    f = -log.force
    fn = f @ n
    ft = np.linalg.norm(f - np.outer(fn, n), axis=1)
    if truth.mu is None:
        assert ft.max() < 1e-9
        return
    vel = np.gradient(log.position, log.sample_time, axis=0)
    vt = np.linalg.norm(vel - np.outer(vel @ n, n), axis=1)
    sliding = (vt > 1e-3) & (fn > 0.5)
    assert sliding.sum() > 200
    np.testing.assert_allclose(ft[sliding] / fn[sliding], truth.mu, rtol=1e-6)
    assert np.all(ft[fn > 0] <= truth.mu * fn[fn > 0] * (1 + 1e-6) + 1e-9)


@pytest.mark.parametrize("name", CASE_NAMES)
def test_harness_log_convention_and_truth(name):
    """Force on the environment points into the surface; truth is consistent with the log."""
    log, truth = mp.case(name)
    spec = mp.CASES[name]
    assert log.sample_time == pytest.approx(truth.sample_time, rel=1e-9)
    assert truth.sample_time == pytest.approx(mp.TIMESTEP * spec.log_every)
    assert np.linalg.norm(truth.normal) == pytest.approx(1.0)
    assert _angle_deg(truth.normal, [0, 0, 1]) == pytest.approx(spec.tilt_deg, abs=1e-9)
    assert truth.surface_offset == pytest.approx(
        float(truth.normal @ np.asarray(mp.PLANE_POINT)) + mp.RADIUS)
    assert truth.n_contacts == 1
    assert 1.0 < truth.contact_start < truth.contact_end < log.t[-1] - 0.3
    inside = (log.t >= truth.contact_start) & (log.t <= truth.contact_end)
    if not truth.force_noise:
        fn = log.force @ truth.normal
        assert np.all(fn[inside] < 0)  # pushes into the surface
        assert np.all(np.linalg.norm(log.force[~inside], axis=1) == 0)
        # before contact the sphere is clear of the plane; at release the (damped,
        # unilateral) soft contact reaches zero force while the sphere is still slightly
        # inside (B v > K p), so the truth boundaries come from the force, not from geometry
        depth = truth.surface_offset - log.position @ truth.normal
        assert depth[log.t < truth.contact_start].max() < 0
        assert depth[-1] < -0.01
        assert depth.max() == pytest.approx(-fn.min() / truth.stiffness, rel=0.1)


def test_harness_noise_and_quantisation():
    """'noisy': 0.05 N white noise on each force axis, positions on a 0.05 mm grid."""
    log, truth = mp.case("noisy")
    assert truth.force_noise == 0.05 and truth.position_quantum == 5e-5
    free = log.t < truth.contact_start - 0.05
    std = log.force[free].std(axis=0)
    np.testing.assert_allclose(std, 0.05, rtol=0.1)
    grid = log.position / truth.position_quantum
    np.testing.assert_allclose(grid, np.round(grid), atol=1e-6)
    clean, _ = mp.case("press_flat")
    assert np.abs(log.position - clean.position).max() <= truth.position_quantum / 2 + 1e-12


def test_harness_deterministic():
    """A case simulated again (no cache) gives bit-identical logs."""
    a, ta = mp.simulate(mp.CASES["noisy"])
    b, tb = mp.case("noisy")
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.force, b.force)
    assert ta.contact_start == tb.contact_start and ta.contact_end == tb.contact_end


# ------------------------------------------------------------------ acceptance
@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_one_segment_per_contact(name, path):
    _, truth = mp.case(name)
    ident, segs = _contacts(name, path)
    spans = [(round(s.start_time, 3), round(s.end_time, 3)) for s in segs]
    assert len(segs) == truth.n_contacts, f"contact segments {spans}"


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_contact_boundaries(name, path):
    _, truth = mp.case(name)
    _, segs = _contacts(name, path)
    start, end = segs[0].start_time, segs[-1].end_time
    assert abs(start - truth.contact_start) <= BOUNDARY_TOL, (
        f"start {start:.4f} s vs MuJoCo {truth.contact_start:.4f} s")
    assert abs(end - truth.contact_end) <= BOUNDARY_TOL, (
        f"end {end:.4f} s vs MuJoCo {truth.contact_end:.4f} s")


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_contact_normal(name, path):
    _, truth = mp.case(name)
    _, segs = _contacts(name, path)
    for s in segs:
        assert s.normal is not None
        err = _angle_deg(s.normal, truth.normal)
        assert err <= NORMAL_TOL_DEG, f"segment {s.index}: normal {s.normal} is {err:.2f} deg off"


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_surface_location(name, path):
    _, truth = mp.case(name)
    _, segs = _contacts(name, path)
    for s in segs:
        assert s.surface_point is not None
        err = float(truth.normal @ s.surface_point) - truth.surface_offset
        assert abs(err) <= SURFACE_TOL, f"segment {s.index}: surface {err * 1e3:.3f} mm off"


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_apparent_stiffness(name, path):
    _, truth = mp.case(name)
    ident, segs = _contacts(name, path)
    K, K_v = truth.stiffness, ident.params.K_v
    expected = K * K_v / (K + K_v)
    for s in segs:
        assert s.apparent_stiffness == pytest.approx(expected, rel=K_APP_REL_TOL), (
            f"segment {s.index}: k_app {s.apparent_stiffness:.2f} "
            f"+- {s.apparent_stiffness_uncertainty} N/m, expected {expected:.2f}")


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", CASE_NAMES)
def test_environment_stiffness(name, path):
    _, truth = mp.case(name)
    ident, segs = _contacts(name, path)
    K, K_v = truth.stiffness, ident.params.K_v
    for s in segs:
        if K < 2 * K_v:
            assert s.environment_stiffness == pytest.approx(K, rel=K_E_REL_TOL), (
                f"segment {s.index}: k_E {s.environment_stiffness:.1f}, truth {K:.1f} N/m")
        else:
            lo, hi = s.environment_stiffness_interval
            assert lo <= K <= hi, f"segment {s.index}: interval [{lo}, {hi}] vs truth {K:.1f}"


@pytest.mark.parametrize("name", CASE_NAMES)
def test_plan_contacts(name):
    """The replay plan has one constrained phase per contact, with MuJoCo's geometry."""
    _, truth = mp.case(name)
    _, plan = _run(name, "plan")
    assert len(plan.contacts) == truth.n_contacts
    for c in plan.contacts:
        assert abs(c["start"] - truth.contact_start) <= BOUNDARY_TOL
        assert abs(c["end"] - truth.contact_end) <= BOUNDARY_TOL
        assert _angle_deg(c["normal"], truth.normal) <= NORMAL_TOL_DEG
        err = float(truth.normal @ np.asarray(c["surface_point"])) - truth.surface_offset
        assert abs(err) <= SURFACE_TOL
