"""Hunt-Crossley vs Kelvin-Voigt identification (issue 14, part 2) against known truth.

Simulated surfaces of known law (``PlaneContactScenario``: the force is the
analytic model of the sampled rigid-tip trajectory, with white force and
position noise): Hunt-Crossley with exponents 1.2-2 and Kelvin-Voigt.
Acceptance: exponent within 0.05 and k within 5 % on Hunt-Crossley data, the
information criterion prefers Kelvin-Voigt on Kelvin-Voigt data (and
Hunt-Crossley on Hunt-Crossley data).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import (
    EstimatorParams,
    PlaneContactScenario,
    data_axes,
    fit_hunt_crossley,
    identify,
)

MEAN_PEN = 2e-3  # m: a soft object, pressed 0.5-3.5 mm
FORCE_AT_MEAN = 5.0  # N


def _scenario(model: str, exponent: float, noise: bool = True) -> PlaneContactScenario:
    k = FORCE_AT_MEAN / MEAN_PEN**exponent
    return PlaneContactScenario(
        model=model, exponent=exponent, stiffness=k,
        damping=25.0 if model == "kelvin-voigt" else 2.0 * k,
        mean_penetration=MEAN_PEN, penetration_amplitude=1.5e-3,
        force_noise=0.05 if noise else 0.0, position_noise=1e-5 if noise else 0.0, seed=5)


@functools.cache
def _identified(model: str, exponent: float):
    sc = _scenario(model, exponent)
    t, p, f = sc.log_arrays(1e-3)
    log = DemonstrationLog(t=t, position=p, force=f, source=f"synthetic {model} {exponent}")
    prm = EstimatorParams(sample_time=1e-3, axes=data_axes(p, f))
    return sc, identify(log, prm), identify(log, prm, contact_models=True)


def _main(ident):
    return max(ident.contact_segments, key=lambda s: s.n_samples)


@pytest.mark.parametrize("exponent", [1.2, 1.5, 1.75, 2.0])
def test_hunt_crossley_exponent_and_stiffness(exponent):
    sc, _, ident = _identified("hunt-crossley", exponent)
    cm = _main(ident).quality["contact_model"]
    hc = cm["hunt_crossley"]
    assert abs(hc["exponent"] - exponent) <= 0.05
    assert abs(hc["k"] / sc.stiffness - 1) <= 0.05
    assert cm["preferred"] == "hunt-crossley"
    # the reported uncertainty is a real one: a 4-sigma band holds the truth
    assert abs(hc["exponent"] - exponent) <= 4 * hc["exponent_stderr"] + 1e-3
    # the surface: within 0.1 mm along the true normal at the contact
    n_true = np.asarray(sc.normal, float)
    true_off = float(n_true @ np.asarray(sc.surface_point))
    assert abs(hc["surface_offset"] - true_off) < 1e-4


def test_kelvin_voigt_data_prefer_kelvin_voigt():
    sc, _, ident = _identified("kelvin-voigt", 1.0)
    cm = _main(ident).quality["contact_model"]
    assert cm["preferred"] == "kelvin-voigt"
    assert cm["delta_bic"] < -10.0
    kv = cm["kelvin_voigt"]
    assert abs(kv["k"] / sc.stiffness - 1) <= 0.05
    assert abs(kv["damping"] / sc.damping - 1) <= 0.2


def test_exact_recovery_on_noise_free_signals():
    """With the analytic velocity the nonlinear fit is exact (a test of the fit alone)."""
    sc = _scenario("hunt-crossley", 1.6, noise=False)
    t = np.arange(0, 10, 1e-3)
    p, f = sc.signals(t)
    _, dh = sc._height(t)
    n = np.asarray(sc.normal, float)
    vel = np.outer(dh, n)  # the tangential part does not enter along n
    off = float(n @ np.asarray(sc.surface_point))
    sel = slice(1500, 8500)
    fit = fit_hunt_crossley(p[sel][:, :2], vel[sel][:, :2], f[sel][:, :2], n[:2], off + 2e-4)
    assert fit.params["exponent"] == pytest.approx(1.6, abs=1e-6)
    assert fit.params["k"] == pytest.approx(sc.stiffness, rel=1e-5)
    assert fit.params["damping"] == pytest.approx(sc.damping, rel=1e-4)
    assert fit.params["surface_offset"] == pytest.approx(off, abs=1e-9)


def test_default_identification_unchanged():
    _, plain, extra = _identified("hunt-crossley", 1.5)
    for a, b in zip(plain.to_dict()["segments"], extra.to_dict()["segments"], strict=True):
        b = dict(b)
        b.pop("contact_model", None)
        assert set(a) == set(b)
        for k in a:
            np.testing.assert_equal(a[k], b[k])


def test_hunt_crossley_without_starting_exponents_is_an_input_error():
    """No starting exponent: one InputError naming the option, not an AttributeError."""
    from impedance_pbd.errors import InputError

    z = np.zeros((4, 3))
    with pytest.raises(InputError, match="exponents0"):
        fit_hunt_crossley(z, z, z, np.array([0.0, 0.0, 1.0]), 0.0, exponents0=())
