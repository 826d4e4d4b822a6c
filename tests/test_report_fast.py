"""The report's fast paths (issue 12's warm demo): fixed inch layouts, Unicode offsets,
plotly figure specs written without plotly.py, figures drawn from the identification on.

Each is checked against matplotlib or plotly themselves, or a closed form."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest


@pytest.fixture(scope="module")
def wall_ident():
    # docs/theory.md §6.1 wall (k_E = 5e4 N/m, b_E = 25 N s/m), as tests/test_perception_identify.py
    from impedance_pbd.perception import EstimatorParams, PlaneContactScenario, identify

    sc = PlaneContactScenario(surface_point=(0.42426, 0.49497, 0.25980), normal=(0, 1, 0),
                              stiffness=5e4, damping=25.0)
    t, pos, force = sc.log_arrays(1e-3, 4.0)  # approach, contact, discontinuities
    log = SimpleNamespace(t=t, position=pos, force=force, source="synthetic")
    return identify(log, EstimatorParams.simulation())


def test_inch_layout_places_the_grid_at_its_margins():
    from matplotlib.figure import Figure

    from impedance_pbd.report._html import inch_layout, legend_right

    fig = Figure(figsize=(8.0, 5.0), dpi=100)
    axs = fig.subplots(2, 3)
    legend_right(axs[0][2], handles=axs[0][2].plot([0, 1], label="a"))
    inch_layout(fig, left=0.7, right=1.2, bottom=0.5, top=0.4, hspace=0.6, wspace=0.3)
    fig.draw_without_rendering()  # the layout engine runs when the figure is drawn
    # in inches, from the figure's lower left corner
    box = [[fig.dpi_scale_trans.inverted().transform_bbox(a.get_window_extent()) for a in row]
           for row in axs]
    assert box[1][0].x0 == pytest.approx(0.7) and box[0][0].y1 == pytest.approx(5.0 - 0.4)
    assert box[1][2].x1 == pytest.approx(8.0 - 1.2) and box[1][0].y0 == pytest.approx(0.5)
    assert box[0][1].x0 - box[0][0].x1 == pytest.approx(0.3)
    assert box[0][0].y0 - box[1][0].y1 == pytest.approx(0.6)
    widths = {round(b.width, 9) for row in box for b in row}
    assert widths == {round((8.0 - 0.7 - 1.2 - 2 * 0.3) / 3, 9)}
    # the legend sits right of the axes, inside the figure
    leg = fig.dpi_scale_trans.inverted().transform_bbox(
        axs[0][2].get_legend().get_window_extent())
    assert leg.x0 > box[0][2].x1 and leg.x1 < 8.0


def test_sci_formatter_ticks_and_offset_match_matplotlib():
    from matplotlib.figure import Figure
    from matplotlib.ticker import ScalarFormatter

    from impedance_pbd.report._html import sci_formatter

    for lo, hi, power in ((0.0, 4.2e4, "\u2074"), (-3e-4, 2e-4, "\u207b\u2074")):
        fig = Figure()
        a, b = fig.subplots(1, 2)
        for ax in (a, b):
            ax.plot([0, 1], [lo, hi])
        ref = ScalarFormatter(useMathText=False)
        ref.set_powerlimits((-3, 4))
        a.yaxis.set_major_formatter(ref)
        b.yaxis.set_major_formatter(sci_formatter((-3, 4)))
        fig.draw_without_rendering()
        ticks = [[t.get_text() for t in ax.get_yticklabels()] for ax in (a, b)]
        assert ticks[0] == ticks[1]
        # matplotlib writes 1e4 / 1e-4; the report's formatter x10 and the same power
        assert ref.get_offset() == "1e" + ("4" if hi > 1 else "\u22124")
        assert b.yaxis.get_offset_text().get_text() == "\u00d710" + power


def test_figure_specs_are_what_plotly_builds():
    import plotly.graph_objects as go
    import plotly.io as pio
    from plotly.subplots import make_subplots

    from impedance_pbd.report import _plotly as P

    heights = [1.0, 1.0, 0.4]
    ref = make_subplots(rows=3, cols=1, shared_xaxes=True, vertical_spacing=0.04,
                        row_heights=heights).to_plotly_json()["layout"]
    grid = P.subplot_grid(3, 0.04, heights)
    for key, axis in grid.items():
        assert axis.keys() == ref[key].keys(), key
        for k, v in axis.items():
            assert v == (pytest.approx(ref[key][k]) if k == "domain" else ref[key][k]), key
    t = np.linspace(0.0, 2.0, 9001)
    y = np.sin(7 * t) + (t > 1.3) * 5.0
    spec = P.finish([P.line_trace(t, y, "a", "#1f77b4", row=3, shape="hv"),
                     P.line_trace(t[:3], y[:3], "b", "#404040", dash="dash", decimated=False)],
                    grid, "title", 500, P.row_spans(3, "rect", 0.5, 1.0, layer="below"))
    fig = go.Figure(spec)  # plotly validates every property (raises on an unknown one)
    ours = json.loads(P.spec_to_json(spec))
    theirs = json.loads(pio.to_json(fig))

    def decoded(v):
        if isinstance(v, dict) and "bdata" in v:
            import base64

            return np.frombuffer(base64.b64decode(v["bdata"]), dtype=v["dtype"]).tolist()
        return v

    for a, b in zip(ours["data"], theirs["data"], strict=True):
        assert {k: decoded(v) for k, v in a.items()} == {k: decoded(v) for k, v in b.items()}
    assert ours["layout"]["template"] == theirs["layout"]["template"]  # plotly_white
    assert ours["layout"]["shapes"] == theirs["layout"]["shapes"]
    # the impact-like step survives the decimation
    xs, ys = P.decimate(t, y)
    assert len(xs) <= 2 * P.MAX_POINTS and ys.max() == np.float32(y.max())


def test_report_embeds_specs_without_importing_plotly():
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from impedance_pbd.report._html import HtmlReport\n"
            "from impedance_pbd.report import _plotly as P\n"
            "t = np.linspace(0, 1, 50)\n"
            "r = HtmlReport('x')\n"
            "r.interactive(P.finish([P.line_trace(t, t, 'a', 'red')], P.subplot_grid(1, 0.0),"
            " 'T', 300), 'cap')\n"
            "h = r.render()\n"
            "print('plotly' in sys.modules, h.count('Plotly.newPlot('),"
            " 'id=\"plot-1\" class=\"plotly-graph-div\"' in h)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["False", "1", "True"]


def test_identification_figures_drawn_in_workers_are_the_same_bytes(wall_ident):
    from impedance_pbd.report._html import figure_to_png
    from impedance_pbd.report._pipeline_figures import FigureDrawing, _identification_makers

    assert set(_identification_makers(wall_ident)) == {
        "force", "speed", "bias", "stiffness", "damping", "mass", "output",
        "contact_directions"}
    drawing = FigureDrawing(workers=2, stems=("force", "speed"))
    drawing.start(wall_ident)
    try:
        futures = drawing._futures
        if not futures:
            pytest.skip("no fork start method here: the figures are drawn in-process")
        assert set(futures) == {"force", "speed"}
        makers = _identification_makers(wall_ident)
        for stem in ("force", "speed"):
            assert futures[stem].result(timeout=60) == figure_to_png(makers[stem]())
    finally:
        drawing.close()
