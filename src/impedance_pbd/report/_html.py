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
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["HtmlReport", "figure_to_png", "new_figure", "subplots_in", "axes_in", "styled"]


_STYLE = {"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9, "axes.grid": True,
          "grid.alpha": 0.3, "svg.hashsalt": "impedance-pbd"}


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


def new_figure(figsize: tuple[float, float]):
    """A :class:`matplotlib.figure.Figure` not registered with pyplot.

    Parameters
    ----------
    figsize : (float, float)
        Width and height in inches.
    """
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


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
        Passed to :meth:`matplotlib.figure.Figure.subplots`.
    """
    if fig is None:
        fig = new_figure(figsize)
    axs = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axs


def axes_in(ax, figsize: tuple[float, float]):
    """``(figure, ax)``: the given Axes and its figure, or a new one of ``figsize``.

    Parameters
    ----------
    ax : matplotlib Axes or None
    figsize : (float, float)
        Size of the new figure when ``ax`` is None, inches.
    """
    if ax is None:
        fig = new_figure(figsize)
        return fig, fig.add_subplot()
    return ax.figure, ax


def figure_to_png(fig, path: str | os.PathLike) -> Path:
    """Save a matplotlib figure as PNG atomically (deterministic metadata).

    Works on a plain :class:`matplotlib.figure.Figure` (no pyplot, no backend
    switch); a figure made with pyplot stays open (closing it is the caller's).

    Parameters
    ----------
    fig : matplotlib Figure
    path : str or path-like
        Output PNG file.

    Returns
    -------
    Path
    """
    import io

    import matplotlib

    from impedance_pbd._io import atomic_write_bytes

    buf = io.BytesIO()
    with matplotlib.rc_context(_STYLE):
        fig.savefig(buf, format="png", metadata={"Software": None}, bbox_inches="tight")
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

    def figure(self, png, caption: str = "", name: str = "figure.png") -> HtmlReport:
        """Embed a PNG (a file path, or a matplotlib Figure rendered here) with a caption.

        Parameters
        ----------
        png : str, path-like or matplotlib Figure
        caption : str
        name : str
            Alt text when ``png`` is a Figure.
        """
        if hasattr(png, "savefig"):
            import io

            import matplotlib

            buf = io.BytesIO()
            with matplotlib.rc_context(_STYLE):
                png.savefig(buf, format="png", metadata={"Software": None},
                            bbox_inches="tight")
            raw, alt = buf.getvalue(), name
        else:
            raw, alt = Path(png).read_bytes(), Path(png).name
        data = base64.b64encode(raw).decode("ascii")
        cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        self._cur().blocks.append(
            f'<figure><img alt="{html.escape(alt)}" '
            f'src="data:image/png;base64,{data}"/>{cap}</figure>'
        )
        return self

    def interactive(self, fig, caption: str = "") -> HtmlReport:
        """Embed an interactive plotly figure; plotly.js is inlined once in the page.

        Parameters
        ----------
        fig : plotly.graph_objects.Figure
        caption : str
        """
        import plotly.io as pio

        self._n_interactive += 1
        div = pio.to_html(fig, full_html=False, include_plotlyjs=False,
                          div_id=f"plot-{self._n_interactive}",
                          config={"displaylogo": False, "responsive": True,
                                  "modeBarButtonsToRemove": ["sendDataToCloud"]})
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
            from plotly.offline import get_plotlyjs

            # plotly.js inline: the page works offline and needs no CDN
            parts.append(f'<script type="text/javascript">{get_plotlyjs()}</script>')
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
