"""Figures of the impedance perception (thesis Figs. 5.2, 5.4-5.8, F.1, F.25-F.27).

Recursive estimates are solid lines, batch estimates horizontal dash-dot
lines over their segment (contact segments; all segments when there is no
contact), the uncertainty ``theta +- sigma`` a gray band, and the
discontinuities (their onsets) dotted vertical lines.  Every ``plot_*``
function draws into a given ``fig`` (or ``ax``), or a new
:class:`matplotlib.figure.Figure`, and returns the Figure; saving is the
caller's (:func:`write_perception_figures` saves them all as PNG).  matplotlib
is imported lazily and no backend is selected.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.report._html import (
    axes_in,
    figure_to_png,
    inch_layout,
    legend_below,
    legend_right,
    sci_formatter,
    styled,
    subplots_in,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from impedance_pbd.perception import Identification

__all__ = [
    "plot_parameter_block",
    "plot_output",
    "plot_speed",
    "plot_force",
    "plot_contact_directions",
    "direction_angles",
    "perception_figures",
    "write_perception_figures",
]

_MAX_POINTS = 20000
_BLOCKS = {"c": ("bias", "N"), "K": ("stiffness", "N/m"), "B": ("damping", "N s/m"),
           "M": ("mass", "kg")}


def _stride(m: int) -> int:
    return max(1, int(np.ceil(m / _MAX_POINTS)))


def _letters(axes) -> list[str]:
    return [AXIS_NAMES[a] for a in axes]


def _discontinuity_lines(ax, ident) -> None:
    for d in ident.discontinuities:
        ax.axvline(d.onset_time, color="k", linestyle=":", linewidth=1.0)


def _robust_limits(values: np.ndarray, extra: list[float]) -> tuple[float, float] | None:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    pts = list(extra)
    if len(v):
        lo, hi = np.percentile(v, [2.0, 98.0])
        pts += [lo, hi]
    pts = [p for p in pts if np.isfinite(p)]
    if not pts:
        return None
    lo, hi = min(pts), max(pts)
    span = hi - lo
    if span <= 0:
        span = max(abs(hi), 1.0) * 0.1
    return lo - 0.15 * span, hi + 0.15 * span


def _batch_segments(ident):
    segs = [s for s in ident.segments if s.batch is not None and s.in_contact]
    if not segs:
        segs = [s for s in ident.segments if s.batch is not None]
    return segs


@styled
def plot_parameter_block(ident: Identification, block: str, fig: Figure | None = None) -> Figure:
    """Recursive and batch estimates of one block of ``Theta_I`` with uncertainty.

    Parameters
    ----------
    ident : Identification
    block : {"c", "K", "B", "M"}
        Bias (Fig. 5.5), stiffness (5.6), damping (5.7) or mass (F.1).
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rec = ident.recursive
    est_params = ident.params
    d = est_params.n_axes
    letters = _letters(est_params.axes)
    name, unit = _BLOCKS[block]
    b0 = {"c": 0, "K": 1, "B": 1 + d, "M": 1 + 2 * d}[block]
    rows = [0] if block == "c" else list(range(d))
    st = _stride(len(rec.t))
    tt = rec.t[::st]
    fig, axs = subplots_in(fig, (4.4 * d, 2.5 * len(rows) + 1.0), len(rows), d, sharex=True,
                           constrained=False)
    bsegs = _batch_segments(ident)
    for ri, a in enumerate(rows):
        for b in range(d):
            ax = axs[ri][b]
            r = b0 + (0 if block == "c" else a)
            th = rec.theta_I[::st, r, b]
            sg = rec.sigma_I[::st, r, b]
            ax.fill_between(tt, th - sg, th + sg, color="0.75", linewidth=0, label="uncertainty")
            ax.plot(tt, th, color="C0", linewidth=1.0, label="recursive")
            bvals = []
            for s in bsegs:
                val = s.batch.theta_I[r, b]
                bvals.append(val)
                ax.plot([s.start_time, s.end_time], [val, val], color="C3", linestyle="-.",
                        linewidth=1.2, label="batch" if s is bsegs[0] else None)
            _discontinuity_lines(ax, ident)
            lim = _robust_limits(th, bvals)
            if lim is not None:
                ax.set_ylim(*lim)
            label = f"c_{letters[b]}" if block == "c" else f"{block}_{letters[a]}{letters[b]}"
            # the unit in the title, not beside the tick labels (which it crowded)
            ax.set_title(f"{label} [{unit}]")
            ax.yaxis.set_major_formatter(sci_formatter((-3, 4)))
            if ri == len(rows) - 1:
                ax.set_xlabel("t [s]")
    handles, labels = axs[0][0].get_legend_handles_labels()
    legend_below(fig, handles, labels, ncol=3)
    fig.suptitle(f"Estimated {name} (K_ab = dF_b/dp_a), A = {est_params.A:g}")
    inch_layout(fig, left=0.6, right=0.2, bottom=0.75, top=0.55, hspace=0.5, wspace=0.6)
    return fig


@styled
def plot_output(ident: Identification, fig: Figure | None = None) -> Figure:
    """Measured ``phi`` versus model output ``phi_hat`` and the error (Fig. 5.8).

    Parameters
    ----------
    ident : Identification
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rec = ident.recursive
    d = ident.params.n_axes
    letters = _letters(ident.params.axes)
    st = _stride(len(rec.t))
    tt = rec.t[::st]
    fig, axs = subplots_in(fig, (4.2 * d, 5.4), 2, d, sharex=True, constrained=False)
    for b in range(d):
        ph = rec.phi[::st, b]
        phh = rec.phi_hat[::st, b]
        ax = axs[0][b]
        ax.plot(tt, ph, color="C0", linewidth=1.0, label="measured phi")
        ax.plot(tt, phh, color="C1", linewidth=1.0, linestyle="--", label="model phi_hat")
        _discontinuity_lines(ax, ident)
        ax.set_title(f"output phi_{letters[b]} (3.14)")
        ax.set_ylabel("N")
        ax = axs[1][b]
        err = ph - phh
        ax.plot(tt, err, color="C2", linewidth=1.0)
        _discontinuity_lines(ax, ident)
        lim = _robust_limits(err, [0.0])
        if lim is not None:
            ax.set_ylim(*lim)
        ax.set_title(f"error phi_{letters[b]} - phi_hat_{letters[b]}")
        ax.set_ylabel("N")
        ax.set_xlabel("t [s]")
    handles, labels = axs[0][0].get_legend_handles_labels()
    legend_below(fig, handles, labels, ncol=2)
    inch_layout(fig, left=0.75, right=0.15, bottom=0.85, top=0.3, hspace=0.45, wspace=0.75)
    return fig


@styled
def plot_speed(ident: Identification, ax: Axes | None = None) -> Figure:
    """Norm of the VSF velocity and the low-speed bound ``X_H/T_H`` (Fig. 5.4).

    Parameters
    ----------
    ident : Identification
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rec = ident.recursive
    est_params = ident.params
    st = _stride(len(rec.t))
    fig, ax = axes_in(ax, (8, 3), constrained=False)
    ax.plot(rec.t[::st], rec.speed[::st], color="C0", linewidth=1.0, label="|dp/dt| (VSF)")
    ax.axhline(est_params.X_H / est_params.T_H, color="C3", linestyle="--", label="X_H / T_H")
    _discontinuity_lines(ax, ident)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("m/s")
    ax.set_title(f"End-effector speed ({est_params.axis_names})")
    legend_right(ax, fontsize=7)
    inch_layout(fig, left=0.8, right=1.3, bottom=0.5, top=0.3)
    return fig


@styled
def plot_force(ident: Identification, ax: Axes | None = None) -> Figure:
    """Identified force components and discontinuities (Fig. 5.2).

    Parameters
    ----------
    ident : Identification
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    est_params = ident.params
    st = _stride(len(ident.time))
    fig, ax = axes_in(ax, (8, 3), constrained=False)
    for b, lb in enumerate(_letters(est_params.axes)):
        ax.plot(ident.time[::st], ident.force[::st, b], linewidth=1.0, label=f"f_{lb}")
    nf = np.linalg.norm(ident.force[::st], axis=1)
    ax.plot(ident.time[::st], nf, color="0.4", linewidth=0.8, label="|f|")
    if est_params.detector == "threshold":
        ax.axhline(est_params.force_threshold, color="C3", linestyle="--", linewidth=0.8,
                   label="threshold")
    _discontinuity_lines(ax, ident)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("N")
    ax.set_title("Force applied to the environment")
    legend_right(ax, fontsize=7)
    inch_layout(fig, left=0.8, right=1.3, bottom=0.5, top=0.3)
    return fig


def direction_angles(U: np.ndarray) -> np.ndarray:
    """Angles of the singular vectors, free of the sign ambiguity of the SVD.

    A singular vector ``u`` and ``-u`` are the same direction; taken as they
    come, their angle to the first axis jumps between ``alpha`` and
    ``180 - alpha`` (0 and 180 degrees for a vector along that axis).  Here a
    vector is a line: with two axes its angle from the first axis toward the
    second is taken modulo 180 degrees within +-90 degrees of its (circular)
    median, the median itself in [-45, 135) degrees (a normal along the second
    axis reads 90, a tangent along the first 0), so a settled direction never
    jumps; with three axes the
    angle between the line and the first axis, ``arccos |u . e_1|`` in
    [0, 90].

    Parameters
    ----------
    U : array, shape (m, d, d)
        Left singular vectors (columns); rows of NaN are kept as NaN.

    Returns
    -------
    ndarray, shape (m, d)
        Degrees.
    """
    U = np.asarray(U, dtype=float)
    m, d, _ = U.shape
    if d != 2:
        return np.degrees(np.arccos(np.clip(np.abs(U[:, 0, :]), 0.0, 1.0)))
    out = np.full((m, d), np.nan)
    for i in range(d):
        ang = np.mod(np.degrees(np.arctan2(U[:, 1, i], U[:, 0, i])), 180.0)
        ok = np.isfinite(ang)
        if not ok.any():
            continue
        # the median of the line angle (circular, period 180), moved into [-45, 135)
        z = np.exp(2j * np.radians(ang[ok]))
        med = np.degrees(np.angle(np.median(z.real) + 1j * np.median(z.imag))) / 2.0
        med = np.mod(med + 45.0, 180.0) - 45.0
        # every sample within +-90 of it: the settled direction never jumps
        out[ok, i] = med + np.mod(ang[ok] - med + 90.0, 180.0) - 90.0
    return out


@styled
def plot_contact_directions(ident: Identification,
                            fig: Figure | None = None) -> Figure | None:
    """Angles of the singular vectors to the first axis and singular values in
    contact (Figs. F.25-F.26), plus the designed ``K_x`` (F.27).

    Parameters
    ----------
    ident : Identification
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure or None
        None when no sample is in contact.
    """
    from impedance_pbd.perception._design import contact_directions, recursive_stiffness_design

    rec = ident.recursive
    est_params = ident.params
    if not np.any(rec.contact):
        return None
    st = _stride(len(rec.t))
    tt = rec.t[::st]
    K = rec.K[::st].copy()
    inc = rec.contact[::st]
    K[~inc] = np.nan
    U, s, _ = contact_directions(K)
    ang = direction_angles(U)
    letters = _letters(est_params.axes)
    d = est_params.n_axes
    fig, axs = subplots_in(fig, (8.5, 7.5), 3, 1, sharex=True, constrained=False)
    axs = axs[:, 0]
    for i in range(d):
        axs[0].plot(tt, ang[:, i], ".", markersize=1.5, label=f"u_{i + 1}")
        axs[1].plot(tt, s[:, i], linewidth=1.0, label=f"sigma_{i + 1}")
    axs[0].set_ylabel("deg")
    what = (f"angle from the {letters[0]} axis toward {letters[1]} (mod 180)"
            if d == 2 else f"angle between the line and the {letters[0]} axis")
    axs[0].set_title(f"singular vectors of K (F.2): {what}")
    axs[1].set_ylabel("N/m")
    axs[1].set_title("singular values of K")
    # designed controller stiffness K_x (F.3) along the recursive normal (Fig. F.27)
    kx = recursive_stiffness_design(U[:, :, 0], est_params.axes, ident.k_f, ident.k_p)
    for a in range(d):
        for b in range(a, d):
            ia, ib = est_params.axes[a], est_params.axes[b]
            axs[2].plot(tt, kx[:, ia, ib], linewidth=1.0,
                        label=f"K_x,{letters[a]}{letters[b]}")
    axs[2].set_ylabel("N/m")
    axs[2].set_title(f"controller stiffness K_x (F.3), k_f = {ident.k_f:g}, k_p = {ident.k_p:g}")
    axs[2].set_xlabel("t [s]")
    for ax in axs:
        _discontinuity_lines(ax, ident)
        legend_right(ax, fontsize=7, markerscale=4)
    inch_layout(fig, left=0.8, right=1.35, bottom=0.5, top=0.3, hspace=0.45)
    return fig


def perception_figures(ident: Identification) -> dict:
    """Every perception figure of an :class:`Identification`, by file stem.

    Parameters
    ----------
    ident : Identification

    Returns
    -------
    dict of str to matplotlib Figure
        ``force`` (5.2), ``speed`` (5.4), ``bias`` (5.5), ``stiffness`` (5.6),
        ``damping`` (5.7), ``mass`` (F.1), ``output`` (5.8) and, when there is
        contact, ``contact_directions`` (F.25-F.27).
    """
    figs = {"force": plot_force(ident), "speed": plot_speed(ident)}
    for blk in ("c", "K", "B", "M"):
        figs[_BLOCKS[blk][0]] = plot_parameter_block(ident, blk)
    figs["output"] = plot_output(ident)
    f = plot_contact_directions(ident)
    if f is not None:
        figs["contact_directions"] = f
    return figs


def write_perception_figures(ident: Identification, out_dir: str | os.PathLike) -> list[Path]:
    """Write all perception figures of an :class:`Identification` as PNG.

    Files: ``force.png`` (5.2), ``speed.png`` (5.4), ``bias.png`` (5.5),
    ``stiffness.png`` (5.6), ``damping.png`` (5.7), ``mass.png`` (F.1),
    ``output.png`` (5.8) and, when there is contact, ``contact_directions.png``
    (F.25-F.27).

    Parameters
    ----------
    ident : Identification
    out_dir : path
        Directory, created if missing.

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [figure_to_png(f, out / f"{stem}.png") for stem, f in perception_figures(ident).items()]
