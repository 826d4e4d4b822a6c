"""A small, dependency-free builder for self-contained HTML reports.

Figures are embedded as base64 PNG ``data:`` URIs, so ``report.html`` can be
mailed or archived on its own.
"""

from __future__ import annotations

import base64
import html
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["HtmlReport", "figure_to_png", "mpl"]


def mpl():
    """Import matplotlib with the non-interactive Agg backend; return pyplot."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9,
                         "axes.grid": True, "grid.alpha": 0.3,
                         "svg.hashsalt": "impedance-pbd"})
    return plt


def figure_to_png(fig, path: str | os.PathLike) -> Path:
    """Save a matplotlib figure as PNG atomically (deterministic metadata) and close it.

    Parameters
    ----------
    fig : matplotlib Figure
    path : str or path-like
        Output PNG file.
    """
    import io

    from impedance_pbd._io import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None}, bbox_inches="tight")
    mplt = mpl()
    mplt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


@dataclass
class _Section:
    title: str
    blocks: list[str] = field(default_factory=list)


class HtmlReport:
    """Collect headings, paragraphs, tables and PNG figures; render one HTML file.

    Parameters
    ----------
    title : str
        Page title.
    """

    def __init__(self, title: str) -> None:
        self.title = title
        self._sections: list[_Section] = []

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

    def figure(self, png_path: str | os.PathLike, caption: str = "") -> HtmlReport:
        """Embed a PNG file (base64) with an optional caption."""
        data = base64.b64encode(Path(png_path).read_bytes()).decode("ascii")
        cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        self._cur().blocks.append(
            f'<figure><img alt="{html.escape(Path(png_path).name)}" '
            f'src="data:image/png;base64,{data}"/>{cap}</figure>'
        )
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
        )
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8"/>',
            f"<title>{html.escape(self.title)}</title><style>{css}</style></head><body>",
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
