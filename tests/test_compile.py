"""First-run compilation: one specialisation per kernel, the background compile.

What a first ``demo`` compiles (README, Performance / first run): every
caller of the estimator kernel passes one array type, so a run compiles it
once whatever the flags of the user's arrays; the background process that
compiles it on a second core starts only for an uncached kernel it knows.
"""

from __future__ import annotations

import sys
import types

import numba
import numpy as np
import pytest

from impedance_pbd.cli import _output
from impedance_pbd.cli._warm import warm_estimator
from impedance_pbd.perception import _kernel as kn
from impedance_pbd.perception._params import EstimatorParams
from impedance_pbd.perception._recursive import RecursiveEstimator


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
    warm_estimator()
    for writeable in (True, False):
        est = RecursiveEstimator()
        est.run(*_log(20, writeable))
    t, pos, frc = _log(1, True)
    est.step(float(est.n_samples * est.params.sample_time), pos[0], frc[0])
    sigs = kn.run_estimator.signatures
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
    monkeypatch.setattr(_output, "_BACKGROUND", {"impedance_pbd.defaults": ("ipbd_fake.kernels",)})


def test_background_compile_starts_only_for_a_known_uncached_module(fake_background,
                                                                     monkeypatch):
    monkeypatch.setattr(_output, "_usable_cpus", lambda: 2)
    assert _output.background_compile(["other.module.kernel"]) == []
    procs = _output.background_compile(["ipbd_fake.kernels.process"])
    assert len(procs) == 1
    assert procs[0].args == [sys.executable, "-m", "impedance_pbd.defaults", "ipbd_fake.kernels"]
    assert procs[0].wait(60) == 0


def test_background_compile_needs_two_cpus(fake_background, monkeypatch):
    monkeypatch.setattr(_output, "_usable_cpus", lambda: 1)
    assert _output.background_compile(["ipbd_fake.kernels.process"]) == []


def test_simulator_signature_is_what_a_run_passes():
    from impedance_pbd.scenarios import build_simulation, load_scenario
    from impedance_pbd.simulation._kernel import SIGNATURE
    from impedance_pbd.simulation._runner import pack_inputs

    p = pack_inputs(*build_simulation(load_scenario("thesis-5.1")))
    args = [p[k] for k in ("arm", "prm", "plant", "env", "ctrl", "gains", "refs", "y0", "dt", "n")]
    assert tuple(numba.typeof(a) for a in args) == SIGNATURE


def test_compile_ahead_compiles_only_an_uncached_kernel(monkeypatch):
    calls = []
    mod = types.ModuleType("ipbd_fake_ahead")
    mod.SIGNATURE = ("sig",)
    mod.kern = types.SimpleNamespace(compile=calls.append)
    monkeypatch.setitem(sys.modules, "ipbd_fake_ahead", mod)
    monkeypatch.setattr(_output, "_AHEAD", {"ipbd_fake_ahead": "kern"})
    _output.compile_ahead(["ipbd_fake_ahead.other"])
    assert calls == []
    _output.compile_ahead(["ipbd_fake_ahead.kern"])
    assert calls == [("sig",)]


def test_named_state_holds_the_count_the_path_and_the_last_time():
    t, pos, frc = _log(200, True)
    est = RecursiveEstimator(EstimatorParams(axes="z"))
    res = est.run(t, pos, frc)
    st = est._state[0]
    assert st["k"] == 200
    assert st["tprev"] == t[-1] and st["t0"] == t[0]
    # the path u_k is the sum of the increments du_k (3.31), du undefined at k = 0
    np.testing.assert_allclose(st["ucum"], np.sum(res.du[1:]), rtol=1e-13)
    np.testing.assert_array_equal(est._hist.f1, frc[-1, [2]])
    np.testing.assert_array_equal(est._hist.f2, frc[-2, [2]])


def test_background_job_warms_the_modules_it_is_given_in_run_order(monkeypatch):
    from impedance_pbd.cli import _warm

    calls = []
    monkeypatch.setattr(_warm, "_WARM", {"refs": lambda: calls.append("refs"),
                                         "est": lambda: calls.append("est")})
    _warm.main(["est"])
    assert calls == ["est"]
    _warm.main(["est", "refs"])  # the references first, whatever the order given
    assert calls == ["est", "refs", "est"]


def test_background_compile_without_an_interpreter_starts_nothing(fake_background, monkeypatch):
    def no_start(*args, **kwargs):
        raise OSError("no interpreter")

    monkeypatch.setattr(_output, "_usable_cpus", lambda: 2)
    monkeypatch.setattr(_output.subprocess, "Popen", no_start)
    assert _output.background_compile(["ipbd_fake.kernels.process"]) == []


def test_estimator_config_names_every_field_once():
    # the packer refuses a missing or an unknown field (a zero would pass silently)
    from impedance_pbd.perception import _kernel as kn

    full = {name: float(i) for i, name in enumerate(kn.CONFIG.names)}
    cfg = kn.pack_config(**full)
    assert cfg.shape == (1,) and [cfg[0][n] for n in kn.CONFIG.names] == list(full.values())
    missing = dict(full)
    del missing["kv"]
    with pytest.raises(KeyError, match="kv"):
        kn.pack_config(**missing)
    with pytest.raises(KeyError, match="typo"):
        kn.pack_config(**full, typo=1.0)
