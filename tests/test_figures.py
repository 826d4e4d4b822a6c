"""Figures: Figure objects (no pyplot, no backend switch), the fixes of issue 12, CLI output."""

from __future__ import annotations

import logging
import subprocess
import sys

import numpy as np
import pytest


@pytest.fixture(scope="module")
def press():
    from impedance_pbd.scenarios import load_scenario, simulate_scenario

    sc = load_scenario("thesis-5.2-press")
    return sc, simulate_scenario(sc)


def test_importing_and_plotting_keep_the_backend_and_pyplot_out():
    code = (
        "import sys, matplotlib\n"
        "matplotlib.use('svg')\n"
        "import impedance_pbd.report as r\n"
        "from impedance_pbd.scenarios import load_scenario, simulate_scenario\n"
        "res = simulate_scenario(load_scenario('thesis-5.2-setpoint'))\n"
        "fig = r.plot_joint_tracking(res)\n"
        "from matplotlib.figure import Figure\n"
        "assert isinstance(fig, Figure)\n"
        "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["svg", "False"]


def test_plot_functions_return_figures_and_draw_into_given_axes(press, tmp_path):
    from matplotlib.figure import Figure

    from impedance_pbd.report import (
        figure_to_png,
        plot_cartesian_errors,
        plot_contact_forces,
        plot_force_and_phase,
    )

    _, r = press
    fig = Figure()
    ax = fig.add_subplot()
    assert plot_contact_forces(r, -10.0, ax=ax) is fig
    assert len(ax.lines) >= 4
    f2 = plot_force_and_phase(r)
    assert isinstance(f2, Figure)
    own = Figure()
    assert plot_cartesian_errors(r, axes=("x", "y"), fig=own) is own
    assert len(own.axes) == 2
    p = figure_to_png(f2, tmp_path / "f.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_coinciding_force_components_are_all_visible_and_labelled(press):
    from impedance_pbd.report import plot_force_and_phase

    _, r = press
    fig = plot_force_and_phase(r)
    ax, phase = fig.axes[0], fig.axes[1]
    labels = [ln.get_label() for ln in ax.lines]
    assert labels == ["f_x (= 0)", "f_y", "f_z (= 0)"]
    # f_x (underneath, wide) and f_z (dashed) differ in style, so neither hides the other
    fx, fz = ax.lines[0], ax.lines[2]
    assert fx.get_linewidth() > fz.get_linewidth() and fz.get_linestyle() == "--"
    lo, hi = phase.get_ylim()
    assert -0.2 < lo < 0 and 1 < hi < 1.2  # a 0/1 signal on a 0-1 axis


def test_replay_phase_axis_is_0_to_1_and_in_the_legend():
    from impedance_pbd.pipeline import load_task, run_task
    from impedance_pbd.report import plot_replay

    res = run_task(load_task("wipe-laboratory"))
    fig = plot_replay(res, res.replays[0])
    twin = fig.axes[-1]
    lo, hi = twin.get_ylim()
    assert (lo, hi) == (-0.05, 1.05)
    (legend,) = fig.legends  # one legend for the figure, below the axes
    texts = [t.get_text() for t in legend.get_texts()]
    assert "phase Q (right)" in texts and "replayed" in texts
    assert len(texts) == len(set(texts))  # each entry once


def test_direction_angles_have_no_sign_jumps():
    from impedance_pbd.report import direction_angles

    rng = np.random.default_rng(1)
    m = 400
    a = np.radians(90 + 2 * np.sin(np.linspace(0, 6, m)))  # the normal, about 90 deg
    n = np.stack([np.cos(a), np.sin(a)], axis=1)
    t = np.stack([np.sin(a), -np.cos(a)], axis=1)  # the tangent, about 0 deg
    U = np.stack([n, t], axis=2)
    U *= rng.choice([-1.0, 1.0], size=(m, 1, 2))  # the SVD's arbitrary signs
    U[10:20] = np.nan
    ang = direction_angles(U)
    ok = np.isfinite(ang[:, 0])
    assert np.all(np.isnan(ang[10:20]))
    assert np.max(np.abs(np.diff(ang[ok], axis=0))) < 1.0
    assert np.allclose(ang[ok, 0], np.degrees(a[ok]))
    assert np.allclose(ang[ok, 1], np.degrees(a[ok]) - 90.0)


def test_report_compares_c8_with_the_lowered_replay():
    from impedance_pbd.report._pipeline_figures import _c8_replay

    assert _c8_replay({"replays": {"nominal": {}, "lowered": {}}}) == "lowered"
    assert _c8_replay({"replays": {"nominal": {}}}) == "nominal"


def test_interactive_figures_decimate_but_keep_peaks():
    from impedance_pbd.report._pipeline_figures import _decimate

    t = np.arange(100_000) * 1e-4
    y = np.zeros_like(t)
    y[54_321] = 31.6  # a one-sample impact
    tt, yy = _decimate(t, y, 4000)
    assert tt.size <= 4100 and yy.max() == np.float32(31.6)
    assert np.all(np.diff(tt) > 0)


def test_simulate_prints_controlled_axes_and_no_negative_zero(tmp_path, capsys):
    from impedance_pbd.cli import main

    out = tmp_path / "press"
    assert main(["simulate", "thesis-5.2-press", "--out", str(out), "--format", "csv",
                 "--no-figures"]) == 0
    text = capsys.readouterr().out
    line = next(ln for ln in text.splitlines() if ln.startswith("max |x - x_ref|"))
    assert "on x, y =" in line and "-0," not in line and "-0]" not in line
    assert main(["simulate", "thesis-5.2-press", "--out", str(tmp_path / "q"), "-q",
                 "--format", "csv", "--no-figures"]) == 0
    assert capsys.readouterr().out == ""


def test_reproduce_formatting():
    from impedance_pbd.cli._reproduce import _fmt, _unit

    assert _unit("-") == "" and _unit("N") == " N"
    assert _fmt(-0.0) == "0" and _fmt(-1e-300) == "-1e-300" and _fmt(-0.5) == "-0.5"
    assert _fmt(np.array([-0.0, 1.0])) == "[0, 1]"


def test_compile_notice_names_uncached_kernels(tmp_path, monkeypatch):
    from impedance_pbd.cli._output import compile_notice

    mod = tmp_path / "ipbd_fresh_kernel_mod.py"
    mod.write_text("from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x + 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    lines: list[str] = []
    assert compile_notice(lines.append, ["ipbd_fresh_kernel_mod"])
    assert len(lines) == 1 and "first run" in lines[0] and "1 kernel" in lines[0]
    import ipbd_fresh_kernel_mod

    ipbd_fresh_kernel_mod.f(1)  # compiles and caches
    lines.clear()
    assert not compile_notice(lines.append, ["ipbd_fresh_kernel_mod"])


def test_cli_handler_levels(capsys):
    import argparse

    from impedance_pbd.cli._output import configure

    log = logging.getLogger("impedance_pbd.test")
    configure(argparse.Namespace(quiet=False, verbose=False))
    log.info("seen")
    log.debug("hidden")
    log.warning("careful")
    out, err = capsys.readouterr()
    assert out == "seen\n" and err == "impedance-pbd: warning: careful\n"
    configure(argparse.Namespace(quiet=True, verbose=False))
    log.info("hidden")
    assert capsys.readouterr().out == ""
    configure(argparse.Namespace(quiet=False, verbose=True))
    log.debug("details")
    assert capsys.readouterr().out == "details\n"
    configure(None)


def test_envelope_keeps_peaks_and_thins():
    """The pixel envelope keeps each column's extremes (an impact survives) and thins."""
    import numpy as np

    from impedance_pbd.report._html import envelope_indices

    t = np.linspace(0.0, 10.0, 20001)
    y = np.sin(t)
    y[12345] = 31.0  # a one-sample impact
    y[777] = -5.0
    keep = envelope_indices(t, y, 0.0, 10.0, 900)
    assert keep is not None and keep.size < 4 * 900 + 8
    assert 12345 in keep and 777 in keep and 0 in keep and 20000 in keep
    assert np.all(np.diff(keep) > 0)


def test_envelope_thins_lines_with_nan_gaps_piece_by_piece():
    """A line broken by NaNs (a recursive estimate before its first value) is thinned:
    one NaN per NaN run is kept, so the same pieces are drawn, each with its extremes."""
    import numpy as np

    from impedance_pbd.report._html import envelope_indices

    t = np.linspace(0.0, 10.0, 20001)
    y = np.cos(3.0 * t)
    y[:3000] = np.nan  # leading NaNs
    y[9000:9100] = np.nan  # a gap
    y[9100] = 7.0  # a peak right after the gap
    y[15000] = -4.0
    keep = envelope_indices(t, y, 0.0, 10.0, 900)
    assert keep is not None and keep.size < 4 * 900 + 8

    def pieces(v):
        fin = ~np.isnan(v)
        edges = np.flatnonzero(np.diff(np.r_[0, fin.astype(int), 0]))
        return [v[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True)]

    full, thin = pieces(y), pieces(y[keep])
    assert len(thin) == len(full) == 2
    for a, b in zip(full, thin, strict=True):
        assert (a[0], a[-1], a.min(), a.max()) == (b[0], b[-1], b.min(), b.max())
    assert 9100 in keep and 15000 in keep and np.isnan(y[keep]).sum() == 2


def test_report_draws_the_png_twins_of_interactive_figures_only_on_request():
    from types import SimpleNamespace

    from impedance_pbd.report._pipeline_figures import _figure_makers

    res = SimpleNamespace(identification=None, replays=[
        SimpleNamespace(perturbation=SimpleNamespace(name=n)) for n in ("nominal", "tilted")])
    every = set(_figure_makers(res))
    static = set(_figure_makers(res, twins=False))
    assert every - static == {"demonstration", "replay_nominal", "replay_tilted"}
    assert {"force", "stiffness", "errors", "stiffness_schedule"} <= static
