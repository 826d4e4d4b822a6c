"""Friction-aware identification (issue 14, part 1) against known truth.

Truth: MuJoCo's exact Coulomb friction (elliptic cone, no-slip solver;
``tests/mujoco_probe.py``: mu from the model, normal stiffness from its own
quasi-static calibration, the plane from the model) and the project
simulator's regularised Coulomb friction (the ``wipe-laboratory`` task,
mu = 0.2 in its scenario file), and constructed signals with a known law.
Acceptance: mu within 0.02; the normal stiffness and surface with the friction
removed within today's tolerances (tests/test_mujoco_validation.py: 2 % on
k_app, 5 % on k_E, 1 mm, 2 deg); the default identification unchanged.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from impedance_pbd.perception import (
    EstimatorParams,
    friction_batch,
    friction_recursive,
    identify,
)

MU_TOL = 0.02
K_APP_REL_TOL = 0.02
K_E_REL_TOL = 0.05
SURFACE_TOL = 1e-3
NORMAL_TOL_DEG = 2.0
K_V = EstimatorParams().K_v


def test_batch_recovers_a_constructed_law():
    """f_t = mu f_n v/sqrt(v^2+eps^2) + b_t v exactly: mu and b_t come back."""
    ts = 1e-3
    t = np.arange(0, 4, ts)
    n = np.array([0.0, 0.0, 1.0])
    x = 0.03 * np.sin(2 * np.pi * 0.4 * t) + 0.01 * np.sin(2 * np.pi * 1.3 * t)
    y = 0.02 * np.cos(2 * np.pi * 0.7 * t)
    pos = np.column_stack([x, y, np.full_like(t, -0.001)])
    v = np.gradient(pos, ts, axis=0)
    fn = 5.0 + 2.0 * np.sin(2 * np.pi * 0.9 * t)
    vt = v.copy()
    vt[:, 2] = 0
    sp = np.linalg.norm(vt, axis=1)
    mu, bt, eps = 0.35, 1.5, 1e-3
    f = mu * fn[:, None] * vt / np.sqrt(sp**2 + eps**2)[:, None] + bt * vt - fn[:, None] * n
    est = friction_batch(pos, f, n, ts, v_eps=eps, velocity=v)
    assert est.mu == pytest.approx(mu, abs=1e-9)
    assert est.b_t == pytest.approx(bt, abs=1e-7)
    track = friction_recursive(pos, f, n, ts, v_eps=eps, velocity=v)
    ok = np.isfinite(track.mu)
    assert ok[-1] and np.allclose(track.mu[ok], mu, atol=1e-8)
    # the wrong law (no viscous part) leaves a residual the right one does not
    bad = friction_batch(pos, f, n, ts, v_eps=eps, velocity=v, viscous=False)
    assert bad.residual_rms > 1e3 * max(est.residual_rms, 1e-15)


mujoco = pytest.importorskip("mujoco")
sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_probe as mp  # noqa: E402

# mu 0.1-0.8 sliding 1-10 cm/s: the 1.5 s minimum-jerk slide peaks at 1.875 x slide / 1.5 s
FRICTION_CASES = {
    "mu0.1_1cm/s": mp.ProbeCase("mu0.1", mu=0.1, slide=0.008, seed=21),
    "mu0.4_5cm/s": mp.ProbeCase("mu0.4", mu=0.4, slide=0.04, seed=22),
    "mu0.8_10cm/s": mp.ProbeCase("mu0.8", mu=0.8, slide=0.08, seed=23),
    "mu0.6_tilted": mp.ProbeCase("mu0.6t", mu=0.6, slide=0.05, tilt_deg=20.0, seed=24),
    "mu0.3_noisy": mp.ProbeCase("mu0.3n", mu=0.3, slide=0.04, force_noise=0.05,
                                position_quantum=1e-5, seed=25),
}


@functools.cache
def _mujoco(name: str):
    log, truth = mp.simulate(FRICTION_CASES[name])
    prm = EstimatorParams(sample_time=log.sample_time)
    return log, truth, identify(log, prm), identify(log, prm, friction=True)


@pytest.mark.parametrize("name", list(FRICTION_CASES))
def test_mujoco_mu_and_normal_impedance(name):
    log, truth, lin, fr = _mujoco(name)
    (seg,) = fr.contact_segments
    q = seg.quality["friction"]
    assert abs(q["mu"] - truth.mu) <= MU_TOL, f"mu {q['mu']:.4f} vs {truth.mu}"
    lo, hi = q["mu_interval"]
    assert lo <= q["mu"] <= hi
    k_exp = truth.stiffness * K_V / (truth.stiffness + K_V)
    assert abs(q["apparent_stiffness"] / k_exp - 1) <= K_APP_REL_TOL
    assert abs(q["environment_stiffness"] / truth.stiffness - 1) <= K_E_REL_TOL
    err = float(truth.normal @ np.asarray(q["surface_point"])) - truth.surface_offset
    assert abs(err) <= SURFACE_TOL
    ang = math.degrees(math.acos(min(1.0, abs(float(truth.normal @ q["normal"])))))
    assert ang <= NORMAL_TOL_DEG
    # the recursive estimate ends near the batch one
    assert abs(q["mu_recursive_end"] - truth.mu) <= MU_TOL


@pytest.mark.parametrize("name", ["mu0.4_5cm/s", "mu0.8_10cm/s"])
def test_friction_removal_improves_on_the_linear_fit(name):
    """The linear fit absorbs the drag (k_E, normal off); removing friction brings both back."""
    log, truth, lin, fr = _mujoco(name)
    (seg,) = fr.contact_segments
    q = seg.quality["friction"]
    lin_err = abs(seg.environment_stiffness / truth.stiffness - 1)
    fr_err = abs(q["environment_stiffness"] / truth.stiffness - 1)
    assert fr_err < 0.5 * lin_err
    ang = lambda n: math.degrees(math.acos(min(1.0, abs(float(truth.normal @ n)))))  # noqa: E731
    assert ang(q["normal"]) < 0.5 * ang(seg.normal)


def test_default_identification_unchanged():
    """friction=True adds quality['friction'] and changes nothing else."""
    log, truth, lin, fr = _mujoco("mu0.4_5cm/s")
    a, b = lin.to_dict(), fr.to_dict()
    for sa, sb in zip(a["segments"], b["segments"], strict=True):
        sb = dict(sb)
        sb.pop("friction", None)
        assert set(sa) == set(sb)
        for k in sa:
            np.testing.assert_equal(sa[k], sb[k])


def test_frictionless_contact_gives_zero_mu():
    log, truth = mp.case("slide_flat")
    ident = identify(log, EstimatorParams(sample_time=log.sample_time), friction=True)
    (seg,) = ident.contact_segments
    assert abs(seg.quality["friction"]["mu"]) <= MU_TOL


def test_project_simulator_wipe_task():
    """The simulator's own regularised Coulomb friction (wipe-laboratory: mu = 0.2)."""
    from impedance_pbd.pipeline import demonstrate, load_task
    from impedance_pbd.pipeline._run import estimator_params, prefilter

    task = load_task("wipe-laboratory")
    mu_true = task.environment.friction
    k_E = task.environment.stiffness
    log = demonstrate(task).log
    ident = identify(prefilter(log, task.identification.prefilter_hz),
                     estimator_params(task, log.sample_time), k_f=task.design.k_f,
                     k_p=task.design.k_p, friction=True)
    main = max(ident.contact_segments, key=lambda s: s.n_samples)
    q = main.quality["friction"]
    assert abs(q["mu"] - mu_true) <= MU_TOL
    assert q["v_eps"] == pytest.approx(task.environment.friction_velocity)
    k_exp = k_E * K_V / (k_E + K_V)
    assert abs(q["apparent_stiffness"] / k_exp - 1) <= K_APP_REL_TOL
    n_true = np.asarray(task.environment.normal, dtype=float)
    ang = math.degrees(math.acos(min(1.0, abs(float(n_true @ q["normal"])))))
    assert ang <= NORMAL_TOL_DEG


@functools.cache
def _compensation():
    from impedance_pbd.pipeline import demonstrate, load_task
    from impedance_pbd.pipeline._friction import friction_compensation_effect

    task = load_task("wipe-laboratory")
    log = demonstrate(task).log
    return task, log, friction_compensation_effect(task, log)


def test_friction_compensation_reduces_the_tangential_error():
    """Leading the setpoint by f_fric / k_p: the drag no longer shows as a tangential lag.

    Expected from the design: uncompensated, the tangential spring k_p lags by
    about mu f_n / k_p (0.2 x 8 N / 2000 N/m = 0.8 mm); compensated, that part goes.
    """
    task, log, r = _compensation()
    unc, comp = r["uncompensated"], r["compensated"]
    lag = task.environment.friction * 8.0 / task.design.k_p
    assert unc["position_error"]["steady"] > 0.5 * lag  # the drag is visible without it
    assert comp["position_error"]["steady"] < 0.6 * unc["position_error"]["steady"]
    assert comp["position_error"]["rms"] < unc["position_error"]["rms"]
    assert comp["force_error"]["steady"] <= 1.1 * unc["force_error"]["steady"]
    assert comp["contact_losses"] == 0


def test_plan_without_compensation_is_the_default_plan():
    from dataclasses import replace

    from impedance_pbd.pipeline import plan_from_log
    from impedance_pbd.pipeline._friction import identify_with_friction, plan_with_friction

    task, log, _ = _compensation()
    # the friction lead alone (the task's inertial lead, docs/theory.md §4.6, adds the force
    # the arm's inertia needs, which the static balance below does not hold)
    task = replace(task, design=replace(task.design, inertial_lead=False))
    _, default = plan_from_log(task, log)
    ident = identify_with_friction(task, log)
    plain = plan_with_friction(task, log, ident, False)
    comp = plan_with_friction(task, log, ident, True)
    np.testing.assert_array_equal(plain.setpoint, default.setpoint)
    np.testing.assert_array_equal(plain.stiffness, default.stiffness)
    # the compensation: the controller's static force K_c (x_ref - x) along the
    # controlled axes balances, through the arm (J_c^T F_c = J^T f), the demonstrated
    # normal force plus the identified drag in the whole tangent plane, where the
    # design is at full weight (after the fade-in)
    from impedance_pbd.perception import friction_force
    from impedance_pbd.pipeline import smooth_demonstration
    from impedance_pbd.pipeline._build import task_robot
    from impedance_pbd.pipeline._primitives import _path_configurations, plan_motion
    from impedance_pbd.signals import downsample

    main = max(ident.contact_segments, key=lambda s: s.n_samples)
    q = main.quality["friction"]
    n = np.asarray(default.contacts[0]["normal"])
    pos, frc = smooth_demonstration(log, task.design.position_filter_hz,
                                    task.design.force_filter_hz)
    fr = friction_force(frc, np.gradient(pos, log.sample_time, axis=0), n, q["mu"], q["b_t"],
                        q["v_eps"])
    factor = round(plain.sample_time / log.sample_time)
    f_model = downsample(np.outer(frc @ n, n) + fr, factor)  # normal part + drag, N
    motion = plan_motion(task, log, comp)
    c = list(comp.controlled_axes)
    robot = task_robot(task)
    qs = _path_configurations(robot, motion, comp.controlled_axes)
    rec = default.contacts[0]
    full = np.flatnonzero((comp.t > rec["start"] + 1.0) & (comp.t < rec["end"] - 1.0))
    worst = 0.0
    for k in full:
        J = robot.jacobian(qs[k])
        F_c = comp.stiffness[k][np.ix_(c, c)] @ (comp.setpoint[k] - motion[k])[c]
        worst = max(worst, float(np.max(np.abs(J[c].T @ F_c - J.T @ f_model[k]))))
    tau_scale = float(np.max(np.abs(robot.jacobian(qs[full[0]]).T @ f_model[full[0]])))
    assert worst < 1e-6 * tau_scale + 1e-9
    # and it is more than the in-plane lead: the drag across the plane moves the normal
    d = comp.setpoint - plain.setpoint
    assert np.max(np.abs(d @ n)) > 1e-4
