"""Figures (PNG) and the self-contained HTML report.

Everything here imports matplotlib lazily (Agg backend), so importing the
numerical core never pulls in a plotting library.
"""

from impedance_pbd.report._html import HtmlReport, figure_to_png

__all__ = ["HtmlReport", "figure_to_png"]
