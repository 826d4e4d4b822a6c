"""Reproduction of the thesis's simulations (sections 5.1 and 5.2).

:func:`reproduce` runs a built-in thesis scenario (plus the variants it must
be compared with) and returns the figures the thesis reports beside the ones
obtained, each with its unit, the criterion it is judged by and whether it
holds.  No files are written here: the CLI (``impedance-pbd reproduce``)
writes ``result.json`` and the figures.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.control import (
    ControlReference,
    apparent_stiffness,
    exact_equilibrium,
    steady_state_directional,
)
from impedance_pbd.errors import InputError
from impedance_pbd.scenarios._build import build_simulation
from impedance_pbd.scenarios._load import load_scenario
from impedance_pbd.simulation import SimResult, simulate

__all__ = ["THESIS_SCENARIOS", "Reproduction", "reproduce", "quantity", "verdict"]

_log = logging.getLogger("impedance_pbd.thesis")

THESIS_SCENARIOS = (
    "thesis-5.1",
    "thesis-5.2-setpoint",
    "thesis-5.2-cartesian",
    "thesis-5.2-joint-approx",
    "thesis-5.2-press",
    "thesis-5.2-slide",
)


@dataclass(frozen=True)
class Reproduction:
    """Outcome of one reproduced scenario.

    Attributes
    ----------
    name : str
    summary : dict
        JSON-able: ``quantities`` (name -> thesis, obtained, unit, criterion,
        ok), ``notes``, ``figures`` (the thesis figures reproduced), ``passed``.
    runs : dict of SimResult
        The main run under key ``"main"`` and any variants.
    """

    name: str
    summary: dict[str, Any]
    runs: dict[str, SimResult] = field(default_factory=dict)


#: two numbers "match" when they agree to the thesis's printed precision (three
#: significant digits, or 1 % in all)
MATCH_TOLERANCE = 0.01


def verdict(obtained: Any, thesis: Any, ok: bool | None) -> str | None:
    """``"matches"``, ``"in range"``, ``"meets criterion"``, ``"fails"`` or None.

    ``matches``: a scalar within :data:`MATCH_TOLERANCE` (relative) of the thesis's
    number; ``in range``: the criterion holds (e.g. within a factor of 2) but the
    numbers do not match; ``meets criterion``: the criterion holds and there is no
    thesis number to match; ``fails``: the criterion does not hold.

    Parameters
    ----------
    obtained : object
    thesis : object
    ok : bool or None

    Returns
    -------
    str or None
    """
    if ok is False:
        return "fails"
    num = (int, float)
    if (isinstance(obtained, num) and isinstance(thesis, num) and not isinstance(thesis, bool)
            and not isinstance(obtained, bool)):
        scale = max(abs(float(thesis)), 1e-300)
        if abs(float(obtained) - float(thesis)) <= MATCH_TOLERANCE * scale:
            return "matches"
        return None if ok is None else "in range"
    return None if ok is None else "meets criterion"


def quantity(obtained: Any, unit: str, thesis: Any = None, criterion: str = "",
             ok: bool | None = None, note: str = "") -> dict[str, Any]:
    """One reported quantity (JSON-able), with its :func:`verdict`.

    Parameters
    ----------
    obtained : object
        The value obtained (number, list or text).
    unit : str
        Its unit (``"-"`` for none).
    thesis : object, optional
        The thesis's figure.
    criterion : str
        How the obtained value is judged.
    ok : bool, optional
        Whether the criterion holds.
    note : str
        A remark.

    Returns
    -------
    dict
    """
    q: dict[str, Any] = {"obtained": obtained, "unit": unit}
    if thesis is not None:
        q["thesis"] = thesis
    if criterion:
        q["criterion"] = criterion
    if ok is not None:
        q["ok"] = bool(ok)
    v = verdict(obtained, thesis, ok)
    if v is not None:
        q["verdict"] = v
    if note:
        q["note"] = note
    return q


def _factor_two(obtained: float, thesis: float) -> bool:
    return 0.5 * thesis <= obtained <= 2.0 * thesis


def _run(sc, controller_changes=None, reference_changes=None, label="main"):
    setup, init, refs = build_simulation(sc if reference_changes is None else dataclasses.replace(
        sc, reference=dataclasses.replace(sc.reference, **reference_changes)))
    if controller_changes:
        setup = dataclasses.replace(setup, controller=dataclasses.replace(setup.controller,
                                                                            **controller_changes))
    _log.debug("%s: simulating %s (%d samples)", sc.name, label, refs.t.size)
    r = simulate(setup, init, refs, metadata={"scenario": sc.name, "variant": label})
    return setup, r


def _steps_summary(sc) -> list[dict[str, Any]]:
    rs = sc.reference
    return [{"time": s.time, "value": list(s.value),
             "omega_n": rs.omega_n if s.omega_n is None else s.omega_n} for s in rs.step]


def _rest_mask(r: SimResult, last: float) -> np.ndarray:
    return r.t >= r.t[-1] - last


def _setpoint(sc) -> Reproduction:
    setup, main = _run(sc)
    _, plain = _run(sc, {"gravity": "plain"}, label="plain g(theta), theta_ref = h(q_d)")
    _, plain_raw = _run(sc, {"gravity": "plain"}, {"motor_offset": False},
                        label="plain g(theta), theta_ref = q_d")
    qd = np.asarray(sc.reference.step[-1].value)
    e_main = np.abs(main.q[-1] - qd)
    e_plain = np.abs(plain.q[-1] - qd)
    e_raw = np.abs(plain_raw.q[-1] - qd)
    quantities = {
        "final_link_error_motor_side_compensation": quantity(
            e_main.tolist(), "rad", thesis="-> 0 (fig. 5.9)",
            criterion="max < 1e-6 rad", ok=e_main.max() < 1e-6),
        "final_link_error_plain_gravity_h_qd": quantity(
            e_plain.tolist(), "rad", criterion="visibly non-zero: max > 1e-5 rad",
            ok=e_plain.max() > 1e-5,
            note="g(theta) instead of g(q_bar(theta)), reference still theta_ref = h(q_d)"),
        "final_link_error_plain_gravity_no_offset": quantity(
            e_raw.tolist(), "rad", criterion="visibly non-zero: max > 1e-4 rad",
            ok=e_raw.max() > 1e-4,
            note="g(theta) and theta_ref = q_d (stiffness unknown, as in the experiments): "
                 "the link sags by about K^-1 g(q_d)"),
    }
    return Reproduction(sc.name, {"quantities": quantities, "figures": ["5.9"],
                                  "steps": _steps_summary(sc)},
                        {"main": main, "plain": plain, "plain_no_offset": plain_raw})


def _tracking(sc, joint: bool) -> Reproduction:
    setup, r = _run(sc)
    emax = np.abs(r.x - r.x_ref).max(0)
    rest = np.abs(r.x - r.x_ref)[_rest_mask(r, 0.5)].max(0)
    thesis_x = [0.00058, 0.000414, 0.00116] if joint else [0.000584, 0.000413, 0.00116]
    quantities: dict[str, Any] = {}
    for i, ax in enumerate(AXIS_NAMES):
        quantities[f"max_abs_error_{ax}"] = quantity(
            float(emax[i]), "m", thesis=thesis_x[i], criterion="within a factor of 2",
            ok=_factor_two(float(emax[i]), thesis_x[i]))
    if joint:
        ej = np.abs(r.q - r.q_ref).max(0)
        for i, th in enumerate([0.000738, 0.00166]):
            quantities[f"max_abs_joint_error_{i + 1}"] = quantity(
                float(ej[i]), "rad", thesis=th, criterion="within a factor of 2",
                ok=_factor_two(float(ej[i]), th))
    quantities["rest_error_last_0.5s"] = quantity(
        rest.tolist(), "m", thesis="-> 0 at rest", criterion="max < 1e-6 m", ok=rest.max() < 1e-6)
    notes = ["The thesis does not give its waypoints; the moves in 'steps' were chosen to "
             "look like its figures (x, y specified, z from the kinematics)."]
    figs = ["5.13", "5.14", "5.15"] if joint else ["5.10", "5.11", "5.12"]
    return Reproduction(sc.name, {"quantities": quantities, "figures": figs, "notes": notes,
                                  "steps": _steps_summary(sc)}, {"main": r})


def _contact(sc) -> Reproduction:
    setup, r = _run(sc)
    env = setup.environment
    k_E = env.law.stiffness
    n = env.plane.normal
    xE = env.plane.point
    gains, _ = setup.controller.gain_sets()
    k_f = float(n @ gains.stiffness_x @ n)
    P = np.eye(3) - np.outer(n, n)
    k_p = float(np.trace(P @ gains.stiffness_x @ P))  # the one tangential controlled axis
    x_ref = r.x_ref[-1]
    ref = ControlReference(x=x_ref, theta=r.theta_ref[-1])
    eq = exact_equilibrium(setup.robot, setup.controller, ref, env, r.q[-1], r.theta[-1])
    f_sim = float(r.force[-1] @ -n)  # normal force on the environment (into it)
    f_eq = float(eq.force @ -n)
    # closed forms (4.50)-(4.51) in the controlled axes
    x_cf, fvec_cf = steady_state_directional(x_ref, xE, n, k_E, k_f, k_p)
    f_cf = float(np.linalg.norm(fvec_cf))
    axes_idx = [{"x": 0, "y": 1, "z": 2}[a] for a in setup.controller.axes]
    dx_eq = float(np.abs(r.x[-1] - eq.x)[axes_idx].max())
    dx_cf = float(np.abs(r.x[-1] - x_cf)[axes_idx].max())
    settle = float(np.ptp(r.normal_force[_rest_mask(r, 0.2)]))
    design = k_f * float(n @ (xE - x_ref))  # (6.8): k_f (x_E - x_ref) along -n
    quantities = {
        "rest_force": quantity(f_sim, "N", thesis="10 N commanded (9.99 N by (4.51))"),
        "rest_force_vs_exact_equilibrium": quantity(
            abs(f_sim - f_eq) / f_eq, "relative", criterion="< 1e-3 (0.1 %)",
            ok=abs(f_sim - f_eq) / f_eq < 1e-3,
            note=f"exact equilibrium of (4.35)-(4.36) by a root finder: {f_eq:.6f} N"),
        "rest_position_vs_exact_equilibrium": quantity(
            dx_eq, "m", criterion="< 1e-4 m (0.1 % of the 0.1 m setpoint offset)",
            ok=dx_eq < 1e-4),
        "rest_force_vs_closed_form_4_51": quantity(
            abs(f_sim - f_cf) / f_cf, "relative", criterion="under about 1 %",
            ok=abs(f_sim - f_cf) / f_cf < 0.01,
            note=f"(4.51): {f_cf:.6f} N; the closed forms assume q = theta (docs/theory.md §4.5)"),
        "rest_position_vs_closed_form_4_50": quantity(dx_cf, "m"),
        "rest_force_error_vs_design_10N": quantity(f_sim - abs(design), "N",
                                                   thesis="small, non-zero (figs. 5.18/5.21)"),
        "rest_tangential_position_error": quantity(
            float(np.abs(P @ (r.x[-1] - x_ref))[axes_idx].max()), "m",
            thesis="small, non-zero (figs. 5.18/5.21)"),
        "force_variation_last_0.2s": quantity(settle, "N", note="at rest if small"),
        "apparent_stiffness": quantity(float(apparent_stiffness(k_E, k_f)), "N/m",
                                       note="k_E k_f/(k_E + k_f), (4.51)"),
    }
    if sc.name == "thesis-5.2-press":
        # docs/theory.md §4.5: independently computed equilibria for the start pose
        # q = (pi/4, -0.38028): 9.98595 N with Lambda(theta), 9.98622 N with
        # Lambda(q_bar(theta)) and plain J(q_bar).
        for mode, spec_value in (("motor", 9.98595), ("link-plain", 9.98622)):
            cfg = dataclasses.replace(setup.controller, error_at=mode)
            th_ref = r.q_ref[-1] if mode == "motor" else r.theta_ref[-1]
            e2 = exact_equilibrium(setup.robot, cfg, ControlReference(x=x_ref, theta=th_ref),
                                   env, r.q[-1], r.theta[-1])
            f2 = float(e2.force @ -n)
            quantities[f"exact_equilibrium_error_at_{mode}"] = quantity(
                f2, "N", thesis=spec_value,
                criterion="docs/theory.md §4.5 independent value, 1e-4 rel",
                ok=abs(f2 - spec_value) / spec_value < 1e-4)
    notes = ["Time step 0.5 ms: with B_theta = 0.0796 and D_xx = 1000 N s/m the fastest "
             "closed-loop mode lies outside the Dormand-Prince stability interval at 1 ms "
             "(see the scenario file)."]
    figs = ["5.16", "5.17", "5.18"] if sc.name.endswith("press") else ["5.19", "5.20", "5.21"]
    return Reproduction(sc.name, {"quantities": quantities, "figures": figs, "notes": notes,
                                  "steps": _steps_summary(sc),
                                  "exact_equilibrium": {"q": eq.q, "theta": eq.theta, "x": eq.x,
                                                        "force": eq.force}},
                        {"main": r})


def _simulation_quantities(r) -> tuple[dict, float, float]:
    """Section 5.1's simulated contact: times, intervals, forces; returns (quantities, on, off)."""
    iv = r.contact_intervals(0.0)
    on, off = (iv[0][0], iv[-1][1]) if iv else (float("nan"), float("nan"))
    switches = r.t[1:][np.diff(r.phase) != 0]
    quantities = {
        "contact_gained": quantity(on, "s", thesis=1.96, criterion="within 0.05 s",
                                   ok=abs(on - 1.96) <= 0.05),
        "contact_lost": quantity(off, "s", thesis=8.03, criterion="within 0.05 s",
                                 ok=abs(off - 8.03) <= 0.05),
        "contact_intervals": quantity([list(v) for v in iv], "s",
                                      criterion="one interval (no bouncing)", ok=len(iv) == 1),
        "phase_switch_times": quantity(switches.tolist(), "s"),
        "max_normal_force": quantity(float(r.normal_force.max()), "N"),
        "force_in_x_z": quantity(float(np.abs(r.force[:, [0, 2]]).max()), "N", thesis=0.0,
                                 criterion="exactly 0 (no friction modelled)",
                                 ok=float(np.abs(r.force[:, [0, 2]]).max()) == 0.0),
    }
    return quantities, on, off


def _discontinuity_quantities(disc, on: float, off: float, params) -> dict:
    """Onset and detection of the two discontinuities against the simulated contact (s)."""
    quantities = {"discontinuities": quantity(
        len(disc), "-", thesis=2, criterion="exactly two (contact gained and lost)",
        ok=len(disc) == 2)}
    u_delay = params.U * params.T_H  # the U-distance at high speed, s
    for label, d, truth in zip(("gained", "lost"), disc, (on, off), strict=False):
        quantities[f"discontinuity_{label}_onset"] = quantity(
            d.onset_time, "s", thesis=1.96 if label == "gained" else 8.03,
            criterion="onset kappa_c within 0.05 s of the simulated contact change",
            ok=abs(d.onset_time - truth) <= 0.05)
        quantities[f"discontinuity_{label}_detection"] = quantity(
            d.detection_time, "s",
            criterion=f"no later than the U-distance ({u_delay:g} s) + 0.05 s after it",
            ok=d.detection_time - truth <= u_delay + 0.05)
    return quantities


def _batch_quantities(seg, k_app: float, k_E: float, y_E: float, params) -> dict:
    """The batch fit of the constrained segment against the thesis's Table 5.2 values."""
    b = seg.batch
    Kb, Bb, cb = np.asarray(b.K), np.asarray(b.B), np.asarray(b.c)
    K_yy = float(Kb[1, 1])
    return {
        "batch_K_yy": quantity(K_yy, "N/m", thesis=694.7,
                               criterion=f"within 1.5 % of k_E K_v/(k_E + K_v) = "
                                         f"{k_app:.2f}",
                               ok=abs(K_yy - k_app) <= 0.015 * k_app),
        "batch_c_y": quantity(float(cb[1]), "N", thesis=-343.9),
        "surface_height": quantity(float(-cb[1] / K_yy), "m", thesis=0.495,
                                   criterion=f"-c_y/K_yy within 1 mm of y_E = {y_E}",
                                   ok=abs(-cb[1] / K_yy - y_E) <= 1e-3),
        "batch_K_xy": quantity(float(Kb[0, 1]), "N/m", thesis=0.0,
                               criterion="|K_xy| < 2 % of K_yy",
                               ok=abs(Kb[0, 1]) < 0.02 * K_yy),
        "batch_K_yx": quantity(float(Kb[1, 0]), "N/m", thesis=0.0,
                               criterion="|K_yx| < 2 % of K_yy",
                               ok=abs(Kb[1, 0]) < 0.02 * K_yy),
        "batch_K_xx": quantity(float(Kb[0, 0]), "N/m", thesis=0.0,
                               criterion="exactly 0 (f_x = 0)", ok=Kb[0, 0] == 0.0),
        "batch_B_yy": quantity(float(Bb[1, 1]), "N s/m", thesis=10.0,
                               criterion="within 15 % of B_v = 10",
                               ok=abs(Bb[1, 1] - params.B_v) <= 0.15 * params.B_v),
        "batch_M_yy": quantity(float(np.asarray(b.M)[1, 1]), "kg", thesis=0.0,
                               criterion="near 0 (no environment mass, Fig. F.1)"),
        "apparent_stiffness_expected": quantity(k_app, "N/m", thesis=690.35),
        "contact_normal": quantity(seg.normal, "-", thesis=[0.0, 1.0, 0.0]),
        "environment_stiffness": quantity(seg.environment_stiffness, "N/m",
                                          thesis=k_E, note="finger compliance removed"),
        "environment_stiffness_uncertainty": quantity(
            seg.environment_stiffness_uncertainty, "N/m"),
    }


def _free_phase_quantities(ident, k_app: float) -> dict:
    """Bias and stiffness of the free phases once the reset transients have died out."""
    quantities: dict = {}
    rec = ident.recursive
    free_ok = []
    for seg in ident.segments:
        if seg.in_contact:
            continue
        t0 = seg.start_time + (0.5 if seg.index > 0 else 0.5)
        sel = (rec.t >= t0) & (rec.t <= seg.end_time)
        if np.count_nonzero(sel) < 10:
            continue
        c_max = float(np.nanmax(np.abs(rec.c[sel])))
        k_max = float(np.nanmax(np.abs(rec.K[sel])))
        free_ok.append((seg.index, c_max, k_max))
    if free_ok:
        c_max = max(v[1] for v in free_ok)
        k_max = max(v[2] for v in free_ok)
        quantities["free_phase_bias_max"] = quantity(
            c_max, "N", thesis=0.0, criterion="|c| < 1 N after 0.5 s of each free phase",
            ok=c_max < 1.0)
        quantities["free_phase_stiffness_max"] = quantity(
            k_max, "N/m", thesis=0.0,
            criterion="|K| < 5 % of the contact K_yy after 0.5 s of each free phase",
            ok=k_max < 0.05 * k_app)
    return quantities


def _identification_demo(sc) -> Reproduction:
    """Section 5.1: simulate the wiping demonstration, then identify it.

    The estimator runs on the simulated x-y end-effector position and the force
    on the environment with K_v = 700, B_v = 10, X_H = 0.02, T_H = 1, A = 0.1,
    U = 0.1 and the model-mismatch detector (docs/theory.md §6.1); batch least squares on
    the constrained segment between the two discontinuities.
    """
    from impedance_pbd.perception import EstimatorParams, identify

    setup, r = _run(sc)
    quantities, on, off = _simulation_quantities(r)
    k_E = float(setup.environment.law.stiffness)
    y_E = float(setup.environment.plane.point[1])
    # -- impedance perception on the simulated demonstration (docs/theory.md §6.1) -----------------
    params = EstimatorParams(axes=(0, 1), sample_time=float(r.t[1] - r.t[0]), K_v=700.0,
                             B_v=10.0, X_H=0.02, T_H=1.0, A=0.1, U=0.1, detector="model",
                             residual_floor_relative=RELATIVE_FLOOR_5_1)
    ident = identify(_LogView(r), params)
    disc = ident.discontinuities
    quantities.update(_discontinuity_quantities(disc, on, off, params))
    contact = [s for s in ident.segments if s.in_contact and s.batch is not None]
    k_app = apparent_stiffness(k_E, params.K_v)
    if len(disc) == 2 and contact:
        seg = max(contact, key=lambda s: s.n_samples)
        quantities.update(_batch_quantities(seg, k_app, k_E, y_E, params))
    # free phases: bias and stiffness near zero once the reset transients (about
    # 0.5 s, docs/theory.md §6.1) have died out
    quantities.update(_free_phase_quantities(ident, k_app))
    summary = {"quantities": quantities,
               "figures": ["5.2", "5.3", "5.4", "5.5", "5.6", "5.7", "5.8", "F.1"],
               "steps": _steps_summary(sc),
               "identification": ident.to_dict(),
               "notes": ["Identification on the simulated x-y end-effector position (link "
                         "side) and the force on the environment, as in section 5.1.",
                         f"Residual floor relative to the force power: {RELATIVE_FLOOR_5_1:g} "
                         "(not in the thesis; with 0 the noise-free data give two extra "
                         "detections while sliding)."]}
    rep = Reproduction(sc.name, summary, {"main": r})
    object.__setattr__(rep, "identification", ident)
    return rep


# Noise-free simulated data: the Tustin model of the series surface + finger fits
# so closely (S ~ 1e-10 N^2) that with A = 0.1 sub-millinewton model errors while
# sliding trip the mismatch test (3.41) twice more; a relative model precision of
# 1e-9 of the force power removes them and leaves the onsets where they were
# (see EstimatorParams.residual_floor_relative and tests/test_reproduce_5_1.py).
RELATIVE_FLOOR_5_1 = 1e-9


class _LogView:
    """A SimResult seen as a demonstration log (t, position, force)."""

    def __init__(self, r: SimResult) -> None:
        self.t = r.t
        self.position = r.x
        self.force = r.force
        self.source = "thesis-5.1 simulation"


def reproduce(name: str) -> Reproduction:
    """Run a thesis scenario and compare with the thesis.

    Parameters
    ----------
    name : str
        One of :data:`THESIS_SCENARIOS`.

    Returns
    -------
    Reproduction
    """
    if name not in THESIS_SCENARIOS:
        raise InputError(f"unknown thesis scenario {name!r}; expected one of "
                         f"{list(THESIS_SCENARIOS)}")
    sc = load_scenario(name)
    _log.debug("%s: %s", name, sc.scenario.description)
    if name == "thesis-5.1":
        rep = _identification_demo(sc)
    elif name == "thesis-5.2-setpoint":
        rep = _setpoint(sc)
    elif name in ("thesis-5.2-cartesian", "thesis-5.2-joint-approx"):
        rep = _tracking(sc, joint=name.endswith("joint-approx"))
    else:
        rep = _contact(sc)
    oks = [q["ok"] for q in rep.summary["quantities"].values() if "ok" in q]
    rep.summary["passed"] = all(oks)
    rep.summary["scenario"] = name
    rep.summary["description"] = sc.scenario.description
    return rep

