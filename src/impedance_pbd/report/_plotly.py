"""Interactive (plotly.js) figures as plain JSON, without building plotly.py objects.

The report's figures are one-column grids of time series sharing the time
axis.  Building them as :mod:`plotly.graph_objects` validated every property
of every trace and shape (most of the report's time in the main process, and
the import of ``plotly.graph_objects``); here a figure is a plain *spec*
``{"data": [...], "layout": {...}}`` of dicts, lists and NumPy arrays, which
:func:`spec_to_json` writes the way plotly.py 6+ does (typed arrays as
base64 ``{"dtype": "f4", "bdata": ...}``, which plotly.js 3 reads), and
:func:`as_figure` turns into a :class:`plotly.graph_objects.Figure` for those
who want one.  plotly.js and the ``plotly_white`` template are read from the
installed ``plotly`` package's data, so no plotly module is imported.
"""

from __future__ import annotations

import base64
import importlib.util
import json
import math
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import plotly.graph_objects as go

__all__ = ["decimate", "line_trace", "subplot_grid", "row_spans", "hline", "finish",
           "spec_to_json", "as_figure", "plotly_js"]

# points kept per interactive trace (min/max per bucket: peaks survive)
MAX_POINTS = 4000


def decimate(t, y, n_max: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Keep each bucket's minimum and maximum (peaks survive), as float32.

    Parameters
    ----------
    t, y : array, shape (m,)
        Time (s) and values.
    n_max : int
        About the number of points kept.

    Returns
    -------
    (ndarray, ndarray)
        float32 time and values, shape (k,), ``k <= m``.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    m = t.size
    if m > n_max:
        w = int(math.ceil(2 * m / n_max))
        nb = m // w
        blk = y[:nb * w].reshape(nb, w)
        base = np.arange(nb) * w
        fin = np.where(np.isfinite(blk), blk, 0.0)
        idx = np.concatenate([base + np.argmin(fin, axis=1), base + np.argmax(fin, axis=1),
                              np.arange(nb * w, m)])
        idx = np.unique(idx)
        t, y = t[idx], y[idx]
    return t.astype(np.float32), y.astype(np.float32)


def _axis_ref(row: int) -> tuple[str, str]:
    return ("x", "y") if row == 1 else (f"x{row}", f"y{row}")


def line_trace(t, y, name: str, color: str, row: int = 1, dash: str | None = None,
               width: float = 1.2, group: str | None = None, show: bool = True,
               shape: str | None = None, decimated: bool = True, **extra: Any) -> dict:
    """A line trace in grid row ``row``; traces of one ``group`` toggle together.

    Parameters
    ----------
    t, y : array, shape (m,)
        Time (s) and values; decimated with :func:`decimate` unless
        ``decimated`` is False.
    name, color : str
        Legend entry and CSS colour.
    row : int
        Grid row, from 1 at the top (:func:`subplot_grid`).
    dash, shape : str, optional
        plotly ``line.dash`` and ``line.shape`` (``"hv"``: steps).
    width : float
        Line width, px.
    group : str, optional
        Legend group (default: ``name``).
    show : bool
        Show a legend entry.
    **extra
        Other trace properties (``fill``, ``hoverinfo``, ...).

    Returns
    -------
    dict
        A plotly ``scatter`` trace.
    """
    if decimated:
        t, y = decimate(t, y)
    line: dict[str, Any] = {"color": color, "width": width}
    if shape:
        line["shape"] = shape
    if dash:
        line["dash"] = dash
    xa, ya = _axis_ref(row)
    return {"type": "scatter", "x": t, "y": y, "name": name, "mode": "lines",
            "legendgroup": group or name, "showlegend": show, "line": line,
            "xaxis": xa, "yaxis": ya, **extra}


def subplot_grid(rows: int, vertical_spacing: float,
                 row_heights: list[float] | None = None) -> dict:
    """Layout axes of a one-column grid sharing its x axis (what plotly's
    ``make_subplots(rows, 1, shared_xaxes=True)`` lays out).

    Parameters
    ----------
    rows : int
    vertical_spacing : float
        Gap between rows, fraction of the plot height.
    row_heights : list of float, optional
        Relative row heights, top first (default: equal).

    Returns
    -------
    dict
        ``xaxis``, ``yaxis``, ``xaxis2``, ... for a plotly layout; every x axis
        matches the bottom one, whose tick labels alone are shown.
    """
    heights = np.asarray(row_heights if row_heights is not None else [1.0] * rows, dtype=float)
    unit = (1.0 - (rows - 1) * vertical_spacing) / float(heights.sum())
    layout: dict[str, Any] = {}
    top = 1.0
    bottom_x = _axis_ref(rows)[0]
    for r in range(1, rows + 1):
        lo = top - unit * float(heights[r - 1])
        xa, ya = _axis_ref(r)
        key = "" if r == 1 else str(r)
        xaxis: dict[str, Any] = {"anchor": ya, "domain": [0.0, 1.0]}
        if r < rows:
            xaxis.update(matches=bottom_x, showticklabels=False)
        layout[f"xaxis{key}"] = xaxis
        layout[f"yaxis{key}"] = {"anchor": xa, "domain": [max(lo, 0.0), top]}
        top = lo - vertical_spacing
    return layout


def row_spans(rows: int, kind: str, x0: float, x1: float, **style: Any) -> list[dict]:
    """Full-height shapes (``kind`` "rect" or "line") from ``x0`` to ``x1`` in each row
    of a :func:`subplot_grid`: what plotly's ``add_vrect``/``add_vline`` add.

    Parameters
    ----------
    rows : int
    kind : {"rect", "line"}
    x0, x1 : float
        Time span, s.
    **style
        Shape properties (``fillcolor``, ``line``, ``layer``).

    Returns
    -------
    list of dict
    """
    return [{"type": kind, "x0": x0, "x1": x1, "y0": 0, "y1": 1,
             "xref": _axis_ref(r)[0], "yref": _axis_ref(r)[1] + " domain", **style}
            for r in range(1, rows + 1)]


def hline(y: float, row: int = 1, **style: Any) -> dict:
    """A horizontal line across grid row ``row`` at ``y`` (plotly's ``add_hline``)."""
    xa, ya = _axis_ref(row)
    return {"type": "line", "x0": 0, "x1": 1, "xref": f"{xa} domain", "y0": y, "y1": y,
            "yref": ya, **style}


def finish(data: list[dict], layout: dict, title: str, height: int,
           shapes: list[dict] | None = None) -> dict:
    """The figure spec: the report's look (``plotly_white``, unified hover, legend below).

    Parameters
    ----------
    data : list of dict
        Traces.
    layout : dict
        Axes (:func:`subplot_grid`, with titles and ranges added).
    title : str
    height : int
        Figure height, px.
    shapes : list of dict, optional

    Returns
    -------
    dict
        ``{"data": data, "layout": layout}``.
    """
    lay = {"template": _template(), **layout,
           "title": {"text": title, "x": 0.01}, "height": height, "hovermode": "x unified",
           "margin": {"l": 70, "r": 20, "t": 60, "b": 40},
           "legend": {"orientation": "h", "y": -0.08, "x": 0}}
    if shapes:
        lay["shapes"] = shapes
    return {"data": data, "layout": lay}


def _plotly_dir() -> Path:
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("the interactive figures need plotly (pip install plotly)")
    return Path(next(iter(spec.submodule_search_locations)))


@lru_cache(maxsize=1)
def _template() -> dict:
    """plotly's ``plotly_white`` template (as ``plotly.io.templates`` holds it)."""
    text = (_plotly_dir() / "package_data" / "templates" / "plotly_white.json").read_text()
    return json.loads(text)


def plotly_js() -> str:
    """The plotly.js bundle of the installed plotly (what ``get_plotlyjs`` returns)."""
    return (_plotly_dir() / "package_data" / "plotly.min.js").read_text(encoding="utf-8")


_DTYPES = {"f4": np.float32, "f8": np.float64, "i4": np.int32, "i1": np.int8, "u1": np.uint8}


def _encode(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        code = next((c for c, t in _DTYPES.items() if o.dtype == t), None)
        if code is None or o.ndim != 1:
            return o.tolist()
        raw = np.ascontiguousarray(o, dtype=np.dtype(_DTYPES[code]).newbyteorder("<"))
        return {"dtype": code, "bdata": base64.b64encode(raw.tobytes()).decode("ascii")}
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON-able: {type(o).__name__}")


def spec_to_json(obj: Any) -> str:
    """Compact JSON of a figure spec (or part of one) for a ``<script>`` block.

    1-D float32/float64/int arrays become plotly's base64 typed arrays; ``</``
    is escaped so that a string cannot close the script.

    Parameters
    ----------
    obj : dict, list or scalar

    Returns
    -------
    str
    """
    return json.dumps(obj, default=_encode, separators=(",", ":")).replace("</", "<\\/")


def as_figure(spec: dict) -> go.Figure:
    """A :class:`plotly.graph_objects.Figure` of a figure spec.

    Parameters
    ----------
    spec : dict
        ``{"data": [...], "layout": {...}}``.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    import plotly.graph_objects as go

    return go.Figure(spec)
