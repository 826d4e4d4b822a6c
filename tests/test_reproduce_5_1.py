"""Thesis section 5.1 reproduced end to end: simulate the wiping demonstration of
table 5.1, then identify it (docs/theory.md §6.1, 6.4 rows 1-11)."""

import numpy as np
import pytest

from impedance_pbd.control import apparent_stiffness
from impedance_pbd.perception import EstimatorParams, identify
from impedance_pbd.thesis._reproduce import RELATIVE_FLOOR_5_1, _LogView, reproduce


@pytest.fixture(scope="module")
def rep():
    return reproduce("thesis-5.1")


def test_every_criterion_holds(rep):
    failed = [k for k, q in rep.summary["quantities"].items() if q.get("ok") is False]
    assert not failed, failed
    assert rep.summary["passed"]


def test_two_discontinuities_at_the_contact_changes(rep):
    r = rep.runs["main"]
    (on, off), = r.contact_intervals(0.0)
    d = rep.identification.discontinuities
    assert len(d) == 2
    # onset kappa_c within 50 ms of the simulated change; detection within U-distance + 50 ms
    assert abs(d[0].onset_time - on) <= 0.05 and abs(d[1].onset_time - off) <= 0.05
    assert 0 <= d[0].detection_time - on <= 0.1 + 0.05
    assert 0 <= d[1].detection_time - off <= 0.1 + 0.05


def test_batch_estimates_of_the_constrained_phase(rep):
    seg = max((s for s in rep.identification.segments if s.in_contact),
              key=lambda s: s.n_samples)
    K, B, c = seg.batch.K, seg.batch.B, seg.batch.c
    k_app = apparent_stiffness(5e4, 700.0)  # docs/theory.md §6.1: 690.335 N/m
    assert k_app == pytest.approx(690.335, abs=1e-3)
    assert K[1, 1] == pytest.approx(k_app, rel=0.015)
    assert -c[1] / K[1, 1] == pytest.approx(0.49497, abs=1e-3)
    assert abs(K[0, 1]) < 0.02 * K[1, 1] and abs(K[1, 0]) < 0.02 * K[1, 1]
    assert K[0, 0] == 0.0 and K[1, 0] == 0.0  # f_x = 0: exactly zero (docs/theory.md §6.4 row 6)
    assert B[1, 1] == pytest.approx(10.0, rel=0.15)


def test_free_phases_are_near_zero_after_the_reset_transient(rep):
    ident = rep.identification
    rec = ident.recursive
    for seg in ident.segments:
        if seg.in_contact:
            continue
        sel = (rec.t >= seg.start_time + 0.5) & (rec.t <= seg.end_time)
        assert np.nanmax(np.abs(rec.c[sel])) < 1.0
        assert np.nanmax(np.abs(rec.K[sel])) < 0.05 * 690.0


def test_without_the_relative_floor_noise_free_data_over_detect(rep):
    # documents why RELATIVE_FLOOR_5_1 exists: with the printed algorithm the model-mismatch
    # test also fires while sliding on these noise-free data, and the floor removes it
    r = rep.runs["main"]
    base = dict(axes=(0, 1), K_v=700.0, B_v=10.0, X_H=0.02, T_H=1.0, A=0.1, U=0.1,
                detector="model")
    plain = identify(_LogView(r), EstimatorParams(**base))
    floored = identify(_LogView(r), EstimatorParams(**base,
                                                    residual_floor_relative=RELATIVE_FLOOR_5_1))
    assert len(plain.discontinuities) > 2
    assert len(floored.discontinuities) == 2
    # the floor does not move the contact onset
    assert plain.discontinuities[0].onset_time == floored.discontinuities[0].onset_time
