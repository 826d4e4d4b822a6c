"""Notebook representation of result objects: one small, escaped HTML table.

Every result class (``Identification``, ``ReplayPlan``, ``SimResult``,
``TaskResult``) has a ``_repr_html_`` that calls :func:`html_summary`, so a
notebook shows a readable summary instead of a dataclass dump.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Sequence
from typing import cast

__all__ = ["html_summary", "fmt"]


def fmt(value: object, unit: str = "", digits: int = 4) -> str:
    """A value for display: floats to ``digits`` significant digits, ``-`` for None/NaN.

    Parameters
    ----------
    value : object
    unit : str
        Appended after a space when given.
    digits : int

    Returns
    -------
    str
    """
    if value is None:
        return "-"
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        text = f"{value + 0.0:.{digits}g}"
    elif hasattr(value, "__len__") and not isinstance(value, str):
        items = cast(Iterable[object], value)  # a sized non-string: a sequence or an array
        text = "[" + ", ".join(fmt(v, "", digits) for v in items) + "]"
    else:
        text = str(value)
    return f"{text} {unit}".strip()


def html_summary(title: str, facts: Iterable[tuple[str, str]],
                 header: Sequence[str] = (), rows: Iterable[Sequence[str]] = ()) -> str:
    """A titled list of facts and an optional table, HTML-escaped.

    Parameters
    ----------
    title : str
    facts : iterable of (str, str)
        Name and value pairs shown above the table.
    header : sequence of str
        Column names of the table (no table when empty).
    rows : iterable of sequence of str
        Table rows.

    Returns
    -------
    str
        An HTML fragment.
    """
    esc = html.escape
    out = [f"<div><strong>{esc(title)}</strong>", "<table>"]
    for k, v in facts:
        out.append(f"<tr><th style='text-align:left'>{esc(k)}</th><td>{esc(v)}</td></tr>")
    out.append("</table>")
    if header:
        out.append("<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>")
        for r in rows:
            out.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>")
        out.append("</table>")
    out.append("</div>")
    return "\n".join(out)
