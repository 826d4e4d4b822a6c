"""First-run compilation: one specialisation per kernel, the background compile.

What a first ``demo`` compiles (README, Performance / first run): every
caller of the estimator kernel passes one array type, so a run compiles it
once whatever the flags of the user's arrays; the background process that
compiles it on a second core starts only for an uncached kernel it knows.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from impedance_pbd.cli import _output
from impedance_pbd.perception import _kernel as kn
from impedance_pbd.perception._params import EstimatorParams
from impedance_pbd.perception._recursive import RecursiveEstimator
from impedance_pbd.perception._warm import warm_up


def _log(n, writeable):
    ts = EstimatorParams().sample_time
    t = np.arange(n) * ts
    pos = np.zeros((n, 3))
    pos[:, 2] = 0.01 * np.sin(t)
    frc = np.zeros((n, 3))
    frc[:, 2] = 5.0 * (t > 0.5 * t[-1])
    for a in (t, pos, frc):
        a.flags.writeable = writeable
    return t, pos, frc


def test_estimator_compiles_one_specialisation():
    warm_up()
    for writeable in (True, False):
        est = RecursiveEstimator()
        est.run(*_log(20, writeable))
    t, pos, frc = _log(1, True)
    est.step(float(est.n_samples * est.params.sample_time), pos[0], frc[0])
    sigs = kn.process.signatures
    assert len(sigs) == 1, sigs
    assert all(sigs[0][i].mutable is False for i in range(3))  # t, pos, frc read-only


def test_readonly_view_leaves_the_callers_array_writable():
    t, pos, frc = _log(5, True)
    est = RecursiveEstimator()
    a = est.run(t, pos, frc)
    b = RecursiveEstimator().run(t.copy(), pos.copy(), frc.copy())
    assert t.flags.writeable and pos.flags.writeable
    np.testing.assert_array_equal(a.theta_I, b.theta_I)


@pytest.fixture
def fake_background(monkeypatch):
    # a module that imports and exits 0 stands in for the estimator's warm-up
    monkeypatch.setattr(_output, "_BACKGROUND", {"ipbd_fake.kernels": "impedance_pbd.defaults"})


def test_background_compile_starts_only_for_a_known_uncached_module(fake_background,
                                                                     monkeypatch):
    monkeypatch.setattr(_output, "_usable_cpus", lambda: 2)
    assert _output.background_compile(["other.module.kernel"]) == []
    procs = _output.background_compile(["ipbd_fake.kernels.process"])
    assert len(procs) == 1
    assert procs[0].args == [sys.executable, "-m", "impedance_pbd.defaults"]
    assert procs[0].wait(60) == 0


def test_background_compile_needs_two_cpus(fake_background, monkeypatch):
    monkeypatch.setattr(_output, "_usable_cpus", lambda: 1)
    assert _output.background_compile(["ipbd_fake.kernels.process"]) == []
