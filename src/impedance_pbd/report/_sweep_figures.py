"""Figures of a robustness sweep (``impedance-pbd sweep``): heat maps over pairs of variables.

Every function returns a :class:`matplotlib.figure.Figure` (no pyplot, no
backend switch) and draws into ``fig`` when one is given.
"""

from __future__ import annotations

import itertools

import numpy as np

from impedance_pbd.report._html import styled, subplots_in

__all__ = ["SWEEP_METRICS", "plot_sweep_heatmaps", "plot_gain_settings"]

#: metric column -> (title, unit, scale to the shown unit)
SWEEP_METRICS = {
    "force_error_relative": ("steady force error / demonstrated force", "%", 100.0),
    "impact_peak": ("impact peak", "N", 1.0),
    "contact_losses": ("contact losses", "", 1.0),
}

_LABEL = {"offset": "offset (mm)", "stiffness": "stiffness (N/m)",
          "stiffness_scale": "stiffness scale", "tilt": "tilt (deg)", "friction": "friction"}
_SCALE = {"offset": 1e3}


def _swept(result) -> list:
    return [a for a in result.spec.grid if len(set(a.values)) > 1 or result.spec.lhs]


def _nominal_rows(result) -> list[dict]:
    gains = result.spec.gains
    g0 = {a.name: result.nominal[a.name] for a in gains}
    return [r for r in result.rows if all(r[k] == v for k, v in g0.items())]


@styled
def plot_sweep_heatmaps(result, metric: str, fig=None):
    """Heat maps of one metric over each pair of swept surface variables.

    Each cell shows the worst value (the maximum) over the other swept
    variables and the seeds, at the nominal gains; a failed replay counts as
    the worst.  On a Latin-hypercube sweep the points are drawn as a
    scatter coloured by the metric.  The nominal surface (offset 0, the
    scenario's stiffness, no tilt, its friction) is marked with a white star.
    With one swept variable the metric is drawn against it.

    Parameters
    ----------
    result : SweepResult
        :func:`impedance_pbd.pipeline._sweep.run_sweep`'s result.
    metric : str
        A key of :data:`SWEEP_METRICS`.
    fig : matplotlib Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    title, unit, scale = SWEEP_METRICS[metric]
    axes_ = _swept(result)
    rows = _nominal_rows(result)
    vals = np.array([r[metric] * scale if not r["error"] else np.nan for r in rows], float)
    worst = np.nanmax(vals) if np.any(np.isfinite(vals)) else 1.0
    vals = np.where(np.isfinite(vals), vals, worst)
    pairs = list(itertools.combinations(axes_, 2))
    label = f"{title} ({unit})" if unit else title
    if not pairs:
        fig, axs = subplots_in(fig, (5.0, 3.2))
        ax = axs[0, 0]
        if axes_:
            a = axes_[0]
            x = np.array([r[a.name] for r in rows]) * _SCALE.get(a.name, 1.0)
            xs = np.unique(x)
            ax.plot(xs, [vals[x == v].max() for v in xs], "o-")
            ax.axvline(result.nominal[a.name] * _SCALE.get(a.name, 1.0), color="k", ls="--",
                       label="nominal")
            ax.set_xlabel(_LABEL[a.name])
            if a.log:
                ax.set_xscale("log")
            ax.legend()
        ax.set_ylabel(label)
        ax.set_title(title)
        return fig
    ncols = min(3, len(pairs))
    nrows = int(np.ceil(len(pairs) / ncols))
    fig, axs = subplots_in(fig, (4.2 * ncols, 3.4 * nrows), nrows, ncols)
    vmax = float(np.max(vals)) if vals.size else 1.0
    vmin = float(np.min(vals)) if vals.size else 0.0
    if vmax <= vmin:
        vmax = vmin + 1.0
    for k, (a, b) in enumerate(pairs):
        ax = axs[k // ncols, k % ncols]
        sa, sb = _SCALE.get(a.name, 1.0), _SCALE.get(b.name, 1.0)
        xa = np.array([r[a.name] for r in rows])
        xb = np.array([r[b.name] for r in rows])
        if result.spec.lhs:
            im = ax.scatter(xa * sa, xb * sb, c=vals, cmap="viridis", vmin=vmin, vmax=vmax,
                            s=18)
        else:
            ua, ub = np.unique(xa), np.unique(xb)
            grid = np.full((ub.size, ua.size), np.nan)
            for i, va in enumerate(ua):
                for j, vb in enumerate(ub):
                    sel = (xa == va) & (xb == vb)
                    if sel.any():
                        grid[j, i] = vals[sel].max()
            im = ax.pcolormesh(_edges(ua * sa, a.log), _edges(ub * sb, b.log), grid,
                               cmap="viridis", vmin=vmin, vmax=vmax, shading="flat")
        ax.plot([result.nominal[a.name] * sa], [result.nominal[b.name] * sb], marker="*",
                ms=14, color="white", mec="black", ls="none", label="nominal")
        if a.log:
            ax.set_xscale("log")
        if b.log:
            ax.set_yscale("log")
        ax.set_xlabel(_LABEL[a.name])
        ax.set_ylabel(_LABEL[b.name])
        ax.grid(False)
        fig.colorbar(im, ax=ax, label=label)
    for k in range(len(pairs), nrows * ncols):
        axs[k // ncols, k % ncols].set_visible(False)
    axs[0, 0].legend(loc="best", fontsize=7)
    fig.suptitle(f"{title}: worst over the other variables and seeds (nominal gains)")
    return fig


def _edges(v: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around sorted centres (geometric midpoints on a log axis)."""
    v = np.asarray(v, float)
    if v.size == 1:
        return np.array([v[0] * 0.9, v[0] * 1.1]) if log else np.array([v[0] - 0.5, v[0] + 0.5])
    if log:
        lv = np.log(v)
        mid = 0.5 * (lv[1:] + lv[:-1])
        return np.exp(np.concatenate([[2 * lv[0] - mid[0]], mid, [2 * lv[-1] - mid[-1]]]))
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


@styled
def plot_gain_settings(summary: dict, fig=None):
    """Fraction of swept surfaces on which the task holds, per gain setting.

    Parameters
    ----------
    summary : dict
        ``sweep.json`` (:func:`impedance_pbd.pipeline._sweep.summarize_sweep`).
    fig : matplotlib Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    settings = summary["gain_settings"]
    nominal = summary["nominal"]
    fig, axs = subplots_in(fig, (max(4.0, 0.5 * len(settings) + 2.0), 3.2))
    ax = axs[0, 0]
    labels = [", ".join(f"{k}={v:g}" for k, v in s["gains"].items()) or "nominal"
              for s in settings]
    fr = [s["holds_fraction"] * 100 for s in settings]
    colors = ["tab:orange" if all(nominal[k] == v for k, v in s["gains"].items())
              else "tab:blue" for s in settings]
    ax.bar(range(len(fr)), fr, color=colors)
    ax.set_xticks(range(len(fr)), labels, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("surfaces where the task holds (%)")
    ax.set_title("gain settings (orange: nominal)")
    return fig
