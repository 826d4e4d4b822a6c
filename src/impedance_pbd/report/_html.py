"""A small builder for self-contained HTML reports, and the matplotlib helpers.

Figures are embedded as base64 PNG ``data:`` URIs and interactive plotly
figures as JSON with plotly.js inlined once in the page, so ``report.html``
can be mailed, archived or opened offline on its own.  matplotlib figures are
plain :class:`matplotlib.figure.Figure` objects: importing this package never
selects a backend or touches pyplot's state.
"""

from __future__ import annotations

import base64
import html
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast, overload

import numpy as np

if TYPE_CHECKING:
    import plotly.graph_objects as go
    from matplotlib.figure import Figure

__all__ = ["HtmlReport", "figure_to_png", "envelope_indices", "new_figure",
           "finish_layout", "subplots_in", "axes_in", "styled", "inch_layout",
           "sci_formatter", "legend_right", "legend_below"]


# axes.titley fixed at 1.0 (matplotlib's place for a title over axes without top tick
# labels): matplotlib then skips measuring the axes to place each title when drawn
_STYLE: dict[Any, Any] = {"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9,
                          "axes.grid": True, "grid.alpha": 0.3, "svg.hashsalt": "impedance-pbd",
                          "axes.titley": 1.0}


def styled(func):
    """Decorator: run a plotting function under the report's matplotlib style.

    The style is a temporary :func:`matplotlib.rc_context`; nothing global (the
    backend, ``rcParams``, pyplot's figure list) is changed.
    """
    import functools

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        import matplotlib

        with matplotlib.rc_context(_STYLE):
            return func(*args, **kwargs)

    return wrapper


def new_figure(figsize: tuple[float, float], constrained: bool = True):
    """A :class:`matplotlib.figure.Figure` not registered with pyplot, constrained layout.

    The constrained layout engine places the axes, labels and legends when the
    figure is drawn, so saving needs no ``bbox_inches="tight"`` (which draws a
    figure twice).

    Parameters
    ----------
    figsize : (float, float)
        Width and height in inches.
    constrained : bool
        False: no layout engine (the caller sets one, :func:`inch_layout`).
    """
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained" if constrained else None)


def finish_layout(fig) -> None:
    """Lay a figure out: nothing for one with a layout engine, ``tight_layout`` otherwise.

    Parameters
    ----------
    fig : matplotlib Figure
    """
    if fig.get_layout_engine() is None:
        fig.tight_layout()


def inch_layout(fig, left: float = 0.8, right: float = 0.2, bottom: float = 0.5,
                top: float = 0.35, hspace: float = 0.4, wspace: float = 0.7) -> None:
    """Lay ``fig``'s subplot grid out with fixed margins and gaps, in inches.

    What the report's figures use instead of the constrained layout, whose
    measuring of every tick label took about half their drawing time: the
    margins are fixed for each figure's labels, and its legends sit in them,
    outside the data (see :func:`legend_right`, :func:`legend_below`).  Set
    only where the figure has no layout engine or has this one (a figure given
    with, say, the constrained layout keeps it).

    Parameters
    ----------
    fig : matplotlib Figure
    left, right, bottom, top : float
        Margins from the figure's edges to the grid, inches.
    hspace, wspace : float
        Gaps between rows and between columns of the grid, inches.
    """
    cls = _inch_layout_class()
    engine = fig.get_layout_engine()
    if engine is None or isinstance(engine, cls):
        fig.set_layout_engine(cls(left=left, right=right, bottom=bottom, top=top,
                                  hspace=hspace, wspace=wspace))


_ENGINE: list = []  # the layout engine class, made (matplotlib imported) on first use


def _inch_layout_class():
    if _ENGINE:
        return _ENGINE[0]
    from matplotlib.layout_engine import LayoutEngine

    class InchLayout(LayoutEngine):
        """Fixed margins and gaps in inches (:func:`inch_layout`), applied when drawn."""

        _adjust_compatible = True
        _colorbar_gridspec = False

        def __init__(self, **params: float) -> None:
            super().__init__()
            self._params = dict(params)

        def execute(self, fig) -> None:
            p = self.get()
            w, h = fig.get_size_inches()
            grid = next((ax.get_subplotspec().get_gridspec() for ax in fig.axes
                         if ax.get_subplotspec() is not None), None)
            nrows, ncols = grid.get_geometry() if grid is not None else (1, 1)
            ax_w = max((w - p["left"] - p["right"] - (ncols - 1) * p["wspace"]) / ncols, 1e-3)
            ax_h = max((h - p["bottom"] - p["top"] - (nrows - 1) * p["hspace"]) / nrows, 1e-3)
            fig.subplots_adjust(left=p["left"] / w, right=1.0 - p["right"] / w,
                                bottom=p["bottom"] / h, top=1.0 - p["top"] / h,
                                wspace=p["wspace"] / ax_w, hspace=p["hspace"] / ax_h)

    _ENGINE.append(InchLayout)
    return InchLayout


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076"
                                            "\u2077\u2078\u2079")


def sci_formatter(power_limits: tuple[int, int] = (-3, 4)):
    """A :class:`~matplotlib.ticker.ScalarFormatter` whose offset reads ``\u00d710\u00b3``.

    The same ticks and offset as ``ScalarFormatter(useMathText=True)``, the
    power written with Unicode superscripts instead of mathtext (whose parser
    took a fifth of a figure's drawing time).

    Parameters
    ----------
    power_limits : (int, int)
        :meth:`~matplotlib.ticker.ScalarFormatter.set_powerlimits`.
    """
    from matplotlib.ticker import ScalarFormatter

    class _UnicodeSci(ScalarFormatter):
        def get_offset(self) -> str:
            # the attributes are private from matplotlib 3.11 (public before)
            oom = getattr(self, "_orderOfMagnitude", None)
            if oom is None:
                oom = self.orderOfMagnitude
            locs = getattr(self, "_locs", None)
            if locs is None:
                locs = self.locs
            if len(locs) == 0 or not (oom or self.offset):
                return ""
            sci = f"\u00d710{str(oom).translate(_SUPERSCRIPT)}" if oom else ""
            off = ""
            if self.offset:
                off = ("+" if self.offset > 0 else "") + self.format_data(self.offset)
            return self.fix_minus(sci + off)

    fmt = _UnicodeSci(useMathText=False)
    fmt.set_powerlimits(power_limits)
    return fmt


def legend_right(ax, gap: float = 0.08, **kwargs):
    """A legend in the right margin, its top at the top of ``ax`` (outside the data).

    Parameters
    ----------
    ax : matplotlib Axes
    gap : float
        Inches between the axes (or what sits right of it) and the legend.
    **kwargs
        Passed to :meth:`~matplotlib.axes.Axes.legend` (``handles``, ``labels``,
        ``fontsize``, ...).
    """
    from matplotlib.transforms import ScaledTranslation, blended_transform_factory

    fig = ax.figure
    at = blended_transform_factory(ax.transAxes, ax.transAxes) + ScaledTranslation(
        gap, 0.0, fig.dpi_scale_trans)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), bbox_transform=at,
                     borderaxespad=0.0, **kwargs)


def legend_below(fig, handles, labels, ncol: int, fontsize: float = 7):
    """A figure legend centred in the bottom margin (one row of ``ncol`` entries).

    Parameters
    ----------
    fig : matplotlib Figure
    handles, labels : list
        Legend entries.
    ncol : int
    fontsize : float
    """
    from matplotlib.transforms import ScaledTranslation

    at = fig.transFigure + ScaledTranslation(0.0, 0.04, fig.dpi_scale_trans)
    return fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                      bbox_transform=at, ncol=ncol, fontsize=fontsize, borderaxespad=0.0)


def subplots_in(fig, figsize: tuple[float, float], nrows: int = 1, ncols: int = 1,
                **kwargs):
    """Axes grid (always 2-D) in ``fig``, or in a new Figure of ``figsize`` when None.

    Parameters
    ----------
    fig : matplotlib Figure or None
        An empty figure to draw into.
    figsize : (float, float)
        Size of the new figure when ``fig`` is None, inches.
    nrows, ncols : int
        Grid shape.
    **kwargs
        Passed to :meth:`matplotlib.figure.Figure.subplots`; ``constrained``
        (default True) to :func:`new_figure`.
    """
    constrained = kwargs.pop("constrained", True)
    if fig is None:
        fig = new_figure(figsize, constrained)
    axs = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axs


def axes_in(ax, figsize: tuple[float, float], constrained: bool = True):
    """``(figure, ax)``: the given Axes and its figure, or a new one of ``figsize``.

    Parameters
    ----------
    ax : matplotlib Axes or None
    figsize : (float, float)
        Size of the new figure when ``ax`` is None, inches.
    constrained : bool
        Passed to :func:`new_figure`.
    """
    if ax is None:
        fig = new_figure(figsize, constrained)
        return fig, fig.add_subplot()
    return ax.figure, ax


def envelope_indices(x: np.ndarray, y: np.ndarray, x0: float, x1: float,
                     n_columns: int) -> np.ndarray | None:
    """Indices of the points that draw a line at ``n_columns`` pixel columns.

    Per pixel column of ``[x0, x1]`` the first, lowest, highest and last point
    are kept (in their order), so the rasterised line is the same to the pixel:
    peaks (impacts) and steps survive.  Points outside ``[x0, x1]`` are dropped
    except the neighbours that carry the line to the edge.  NaN values of ``y``
    break a line into pieces: each piece is thinned on its own and the first
    NaN of each run of NaNs is kept, so the same pieces are drawn (a recursive
    estimate that starts as NaN is thinned too).

    Parameters
    ----------
    x, y : ndarray, shape (m,)
        Line data; ``x`` non-decreasing and finite, ``y`` finite or NaN.
    x0, x1 : float
        The axes' x-limits.
    n_columns : int
        Pixel columns across ``[x0, x1]``.

    Returns
    -------
    ndarray of int or None
        Sorted indices into the data, or None when thinning would not halve it.
    """
    m = x.size
    if m <= 8 * n_columns or not x1 > x0:
        return None
    col = np.floor((x - x0) * (n_columns / (x1 - x0))).astype(np.int64)
    col = np.clip(col, -1, n_columns)  # -1 / n_columns: everything left / right of the axes
    nan = np.isnan(y)
    if nan.any():
        # a new group at every NaN run: the pieces between NaNs are thinned apart
        key = col + (n_columns + 2) * np.cumsum(nan)
        fin = np.flatnonzero(~nan)
        first_nan = np.flatnonzero(nan & ~np.r_[False, nan[:-1]])
        keep = np.union1d(fin[_column_envelope(key[fin], y[fin])], first_nan)
    else:
        keep = _column_envelope(col, y)
    if 2 * keep.size > m:
        return None
    return keep


def _column_envelope(col: np.ndarray, y: np.ndarray) -> np.ndarray:
    """First, last, lowest and highest point of each run of equal ``col`` (sorted)."""
    m = col.size
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    ends = np.r_[starts[1:], m] - 1
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    # the first index of each run that attains its minimum / maximum
    run = np.repeat(np.arange(starts.size), ends - starts + 1)
    i_lo = np.full(starts.size, m)
    i_hi = np.full(starts.size, m)
    idx = np.arange(m)
    np.minimum.at(i_lo, run[y == lo[run]], idx[y == lo[run]])
    np.minimum.at(i_hi, run[y == hi[run]], idx[y == hi[run]])
    return np.unique(np.concatenate([starts, ends, i_lo, i_hi]))


def _thin_lines(fig) -> list:
    """Replace long lines' data by their pixel envelope; returns what to restore."""
    from matplotlib.lines import Line2D

    width_px = max(int(math.ceil(fig.get_figwidth() * fig.dpi)), 1)
    saved = []
    for ax in fig.axes:
        for line in ax.get_children():
            if not isinstance(line, Line2D) or line.get_marker() not in (None, "", "None",
                                                                          " ", "none"):
                continue
            xd, yd = line.get_xdata(orig=True), line.get_ydata(orig=True)
            try:
                x = np.asarray(xd, dtype=float)
                y = np.asarray(yd, dtype=float)
            except (TypeError, ValueError):
                continue
            if x.ndim != 1 or x.shape != y.shape or x.size <= 8 * width_px:
                continue
            if (not np.isfinite(x).all() or np.isinf(y).any()
                    or np.any(np.diff(x) < 0)):
                continue
            if ax.get_xscale() != "linear":
                continue
            x0, x1 = sorted(ax.get_xlim())
            keep = envelope_indices(x, y, x0, x1, width_px)
            if keep is None:
                continue
            saved.append((line, xd, yd))
            line.set_data(x[keep], y[keep])
    return saved


#: PNG encoding: zlib level 1 instead of Pillow's 6 (measured on the demo's 10 figures:
#: 1.1 instead of 1.8 s of CPU to draw and encode them, 880 instead of 805 kB)
_PNG = {"compress_level": 1}


def _print_png_once(fig, buf) -> None:
    """``fig.savefig(buf, format="png")`` for a figure with fixed margins, drawn once.

    ``savefig`` draws a figure that has a layout engine twice (once without
    painting, so that the engine's positions are final); the fixed inch layout
    (:func:`inch_layout`) needs no such pass, so the Agg canvas prints it
    directly: the same bytes, in about two thirds of the time.  The figure's
    own canvas is put back afterwards.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    old = fig.canvas
    try:
        FigureCanvasAgg(fig).print_png(buf, metadata={"Software": None}, pil_kwargs=_PNG)
    finally:
        fig.set_canvas(old)


@overload
def figure_to_png(fig: Figure, path: None = None) -> bytes: ...
@overload
def figure_to_png(fig: Figure, path: str | os.PathLike) -> Path: ...
def figure_to_png(fig: Figure, path: str | os.PathLike | None = None) -> Path | bytes:
    """Save a matplotlib figure as PNG atomically (deterministic metadata).

    Works on a plain :class:`matplotlib.figure.Figure` (no pyplot, no backend
    switch); a figure made with pyplot stays open (closing it is the caller's).
    A figure with a layout engine is saved as it is (the report's figures, with
    fixed inch margins, drawn once: :func:`inch_layout`); one without is saved
    with ``bbox_inches="tight"`` (drawn twice).
    Long lines are drawn from their envelope at the figure's pixel resolution
    (first, lowest, highest and last point of each pixel column: the same
    pixels, peaks kept); the figure's own data are restored afterwards.

    Parameters
    ----------
    fig : matplotlib Figure
    path : str or path-like, optional
        Output PNG file; None returns the PNG's bytes instead.

    Returns
    -------
    Path or bytes
    """
    import io

    import matplotlib

    buf = io.BytesIO()
    tight: dict[str, Any] = {} if fig.get_layout_engine() is not None else {"bbox_inches": "tight"}
    with matplotlib.rc_context(_STYLE):
        saved = _thin_lines(fig)
        try:
            if isinstance(fig.get_layout_engine(), _inch_layout_class()) \
                    and fig.dpi == matplotlib.rcParams["savefig.dpi"]:
                _print_png_once(fig, buf)
            else:
                fig.savefig(buf, format="png", metadata={"Software": None}, pil_kwargs=_PNG,
                            **tight)
        finally:
            for line, xd, yd in saved:
                line.set_data(xd, yd)
    if path is None:
        return buf.getvalue()
    from impedance_pbd._io import atomic_write_bytes

    return atomic_write_bytes(path, buf.getvalue())


@dataclass
class _Section:
    title: str
    blocks: list[str] = field(default_factory=list)


class HtmlReport:
    """Collect headings, paragraphs, tables, PNG and plotly figures; render one HTML file.

    Parameters
    ----------
    title : str
        Page title.
    """

    def __init__(self, title: str) -> None:
        self.title = title
        self._sections: list[_Section] = []
        self._n_interactive = 0

    def section(self, title: str) -> HtmlReport:
        """Start a new section with a heading."""
        self._sections.append(_Section(title))
        return self

    def _cur(self) -> _Section:
        if not self._sections:
            self.section(self.title)
        return self._sections[-1]

    def paragraph(self, text: str) -> HtmlReport:
        """Add a paragraph of plain text (escaped)."""
        self._cur().blocks.append(f"<p>{html.escape(text)}</p>")
        return self

    def table(self, rows: list[list[Any]], header: list[str] | None = None) -> HtmlReport:
        """Add a table; floats are shown with 6 significant digits."""

        def fmt(v: Any) -> str:
            if isinstance(v, float):
                return f"{v:.6g}"
            return html.escape(str(v))

        out = ["<table>"]
        if header:
            out.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
        for r in rows:
            out.append("<tr>" + "".join(f"<td>{fmt(v)}</td>" for v in r) + "</tr>")
        out.append("</table>")
        self._cur().blocks.append("".join(out))
        return self

    def figure(self, png: str | os.PathLike | bytes | Figure, caption: str = "",
               name: str = "figure.png") -> HtmlReport:
        """Embed a PNG (a file path, or a matplotlib Figure rendered here) with a caption.

        Parameters
        ----------
        png : str, path-like, bytes or matplotlib Figure
            A PNG file, a PNG's bytes, or a figure rendered with :func:`figure_to_png`.
        caption : str
        name : str
            Alt text when ``png`` is a Figure or bytes.
        """
        if hasattr(png, "savefig"):
            raw, alt = figure_to_png(cast("Figure", png)), name  # a Figure (duck-typed)
        elif isinstance(png, bytes):
            raw, alt = png, name
        else:
            raw, alt = Path(png).read_bytes(), Path(png).name
        data = base64.b64encode(raw).decode("ascii")
        cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        self._cur().blocks.append(
            f'<figure><img alt="{html.escape(alt)}" '
            f'src="data:image/png;base64,{data}"/>{cap}</figure>'
        )
        return self

    def interactive(self, fig: go.Figure | dict, caption: str = "") -> HtmlReport:
        """Embed an interactive plotly figure; plotly.js is inlined once in the page.

        Parameters
        ----------
        fig : plotly.graph_objects.Figure or dict
            A Figure, or a figure spec ``{"data": [...], "layout": {...}}`` of
            plain values and NumPy arrays (:mod:`impedance_pbd.report._plotly`),
            written as JSON here without importing plotly.
        caption : str
        """
        from impedance_pbd.report._plotly import spec_to_json

        self._n_interactive += 1
        div_id = f"plot-{self._n_interactive}"
        config = {"displaylogo": False, "responsive": True,
                  "modeBarButtonsToRemove": ["sendDataToCloud"]}
        if isinstance(fig, dict):
            height = fig.get("layout", {}).get("height")
            style = f"height:{int(height)}px; width:100%;" if height else "width:100%;"
            div = (f'<div id="{div_id}" class="plotly-graph-div" style="{style}"></div>'
                   f'<script type="text/javascript">Plotly.newPlot("{div_id}", '
                   f'{spec_to_json(fig.get("data", []))}, '
                   f'{spec_to_json(fig.get("layout", {}))}, {spec_to_json(config)});</script>')
        else:
            import plotly.io as pio

            div = pio.to_html(fig, full_html=False, include_plotlyjs=False, div_id=div_id,
                              config=config)
        cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        self._cur().blocks.append(f'<figure class="interactive">{div}{cap}</figure>')
        return self

    def render(self) -> str:
        """Return the complete HTML document."""
        css = (
            "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;"
            "padding:0 1em;color:#222}h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;"
            "padding-bottom:.2em;margin-top:2em}table{border-collapse:collapse;margin:1em 0}"
            "td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}"
            "th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}"
            "figure{margin:1em 0}img{max-width:100%}figcaption{color:#555;font-size:.9em}"
            "figure.interactive{border:1px solid #eee}"
        )
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8"/>',
            f"<title>{html.escape(self.title)}</title><style>{css}</style>",
        ]
        if self._n_interactive:
            from impedance_pbd.report._plotly import plotly_js

            # plotly.js inline: the page works offline and needs no CDN
            parts.append(f'<script type="text/javascript">{plotly_js()}</script>')
        parts += [
            "</head><body>",
            f"<h1>{html.escape(self.title)}</h1>",
        ]
        for s in self._sections:
            parts.append(f"<h2>{html.escape(s.title)}</h2>")
            parts.extend(s.blocks)
        parts.append("</body></html>")
        return "\n".join(parts) + "\n"

    def write(self, path: str | os.PathLike) -> Path:
        """Render and write the report atomically."""
        from impedance_pbd._io import atomic_write_text

        return atomic_write_text(path, self.render())
