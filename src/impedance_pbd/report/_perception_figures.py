"""Figures of the impedance perception (thesis Figs. 5.2, 5.4-5.8, F.1, F.25-F.27).

Recursive estimates are solid lines, batch estimates horizontal dash-dot
lines over their segment (contact segments; all segments when there is no
contact), the uncertainty ``theta +- sigma`` a gray band, and the
discontinuities (their onsets) dotted vertical lines.  matplotlib is imported
lazily with the Agg backend.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = [
    "plot_parameter_block",
    "plot_output",
    "plot_speed",
    "plot_force",
    "plot_contact_directions",
    "write_perception_figures",
]

_MAX_POINTS = 20000
_BLOCKS = {"c": ("bias", "N"), "K": ("stiffness", "N/m"), "B": ("damping", "N s/m"),
           "M": ("mass", "kg")}


def _stride(m: int) -> int:
    return max(1, int(np.ceil(m / _MAX_POINTS)))


def _letters(axes) -> list[str]:
    return ["xyz"[a] for a in axes]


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


def plot_parameter_block(ident, block: str, out_dir: str | os.PathLike) -> Path:
    """Recursive and batch estimates of one block of ``Theta_I`` with uncertainty.

    Parameters
    ----------
    ident : Identification
    block : {"c", "K", "B", "M"}
        Bias (Fig. 5.5), stiffness (5.6), damping (5.7) or mass (F.1).
    out_dir : path
        Directory; the file is ``<bias|stiffness|damping|mass>.png``.

    Returns
    -------
    Path
    """
    from impedance_pbd.report._html import figure_to_png, mpl

    plt = mpl()
    rec = ident.recursive
    prm = ident.params
    d = prm.n_axes
    letters = _letters(prm.axes)
    name, unit = _BLOCKS[block]
    b0 = {"c": 0, "K": 1, "B": 1 + d, "M": 1 + 2 * d}[block]
    rows = [0] if block == "c" else list(range(d))
    st = _stride(len(rec.t))
    tt = rec.t[::st]
    fig, axs = plt.subplots(len(rows), d, figsize=(4.2 * d, 2.6 * len(rows) + 0.6),
                            squeeze=False, sharex=True)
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
            ax.set_title(label)
            ax.set_ylabel(unit)
            if ri == len(rows) - 1:
                ax.set_xlabel("t [s]")
    axs[0][0].legend(loc="best", fontsize=7)
    fig.suptitle(f"Estimated {name} (K_ab = dF_b/dp_a), A = {prm.A:g}")
    return figure_to_png(fig, Path(out_dir) / f"{name}.png")


def plot_output(ident, out_dir: str | os.PathLike) -> Path:
    """Measured ``phi`` versus model output ``phi_hat`` and the error (Fig. 5.8)."""
    from impedance_pbd.report._html import figure_to_png, mpl

    plt = mpl()
    rec = ident.recursive
    d = ident.params.n_axes
    letters = _letters(ident.params.axes)
    st = _stride(len(rec.t))
    tt = rec.t[::st]
    fig, axs = plt.subplots(2, d, figsize=(4.2 * d, 5.2), squeeze=False, sharex=True)
    for b in range(d):
        ph = rec.phi[::st, b]
        phh = rec.phi_hat[::st, b]
        ax = axs[0][b]
        ax.plot(tt, ph, color="C0", linewidth=1.0, label="measured phi")
        ax.plot(tt, phh, color="C1", linewidth=1.0, linestyle="--", label="model phi_hat")
        _discontinuity_lines(ax, ident)
        ax.set_title(f"output phi_{letters[b]} (3.14)")
        ax.set_ylabel("N")
        ax.legend(loc="best", fontsize=7)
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
    return figure_to_png(fig, Path(out_dir) / "output.png")


def plot_speed(ident, out_dir: str | os.PathLike) -> Path:
    """Norm of the VSF velocity and the low-speed bound ``X_H/T_H`` (Fig. 5.4)."""
    from impedance_pbd.report._html import figure_to_png, mpl

    plt = mpl()
    rec = ident.recursive
    prm = ident.params
    st = _stride(len(rec.t))
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(rec.t[::st], rec.speed[::st], color="C0", linewidth=1.0, label="|dp/dt| (VSF)")
    ax.axhline(prm.X_H / prm.T_H, color="C3", linestyle="--", label="X_H / T_H")
    _discontinuity_lines(ax, ident)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("m/s")
    ax.set_title(f"End-effector speed ({prm.axis_names})")
    ax.legend(loc="best", fontsize=7)
    return figure_to_png(fig, Path(out_dir) / "speed.png")


def plot_force(ident, out_dir: str | os.PathLike) -> Path:
    """Identified force components and discontinuities (Fig. 5.2)."""
    from impedance_pbd.report._html import figure_to_png, mpl

    plt = mpl()
    prm = ident.params
    st = _stride(len(ident.time))
    fig, ax = plt.subplots(figsize=(7, 3))
    for b, lb in enumerate(_letters(prm.axes)):
        ax.plot(ident.time[::st], ident.force[::st, b], linewidth=1.0, label=f"f_{lb}")
    nf = np.linalg.norm(ident.force[::st], axis=1)
    ax.plot(ident.time[::st], nf, color="0.4", linewidth=0.8, label="|f|")
    if prm.detector == "threshold":
        ax.axhline(prm.force_threshold, color="C3", linestyle="--", linewidth=0.8,
                   label="threshold")
    _discontinuity_lines(ax, ident)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("N")
    ax.set_title("Force applied to the environment")
    ax.legend(loc="best", fontsize=7)
    return figure_to_png(fig, Path(out_dir) / "force.png")


def plot_contact_directions(ident, out_dir: str | os.PathLike) -> Path | None:
    """Angles of the singular vectors to the first axis and singular values in
    contact (Figs. F.25-F.26), plus the designed ``K_x`` (F.27).

    Returns None when no sample is in contact.
    """
    from impedance_pbd.perception._design import contact_directions, stiffness_design
    from impedance_pbd.report._html import figure_to_png, mpl

    rec = ident.recursive
    prm = ident.params
    if not np.any(rec.contact):
        return None
    plt = mpl()
    st = _stride(len(rec.t))
    tt = rec.t[::st]
    K = rec.K[::st].copy()
    inc = rec.contact[::st]
    K[~inc] = np.nan
    U, s, ang = contact_directions(K)
    letters = _letters(prm.axes)
    d = prm.n_axes
    fig, axs = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    for i in range(d):
        axs[0].plot(tt, ang[:, i], ".", markersize=1.5, label=f"u_{i + 1}")
        axs[1].plot(tt, s[:, i], linewidth=1.0, label=f"sigma_{i + 1}")
    axs[0].set_ylabel("deg")
    axs[0].set_title(f"angle of the singular vectors to the {letters[0]} axis (F.2)")
    axs[1].set_ylabel("N/m")
    axs[1].set_title("singular values of K")
    # designed controller stiffness K_x (F.3) along the recursive normal
    kx = np.full((len(tt), 3, 3), np.nan)
    for j in np.nonzero(np.all(np.isfinite(U[:, :, 0]), axis=1))[0]:
        n3 = np.zeros(3)
        n3[list(prm.axes)] = U[j, :, 0]
        kx[j] = stiffness_design(n3, ident.k_f, ident.k_p)
    for a in range(d):
        for b in range(a, d):
            ia, ib = prm.axes[a], prm.axes[b]
            axs[2].plot(tt, kx[:, ia, ib], linewidth=1.0,
                        label=f"K_x,{letters[a]}{letters[b]}")
    axs[2].set_ylabel("N/m")
    axs[2].set_title(f"controller stiffness K_x (F.3), k_f = {ident.k_f:g}, k_p = {ident.k_p:g}")
    axs[2].set_xlabel("t [s]")
    for ax in axs:
        _discontinuity_lines(ax, ident)
        ax.legend(loc="best", fontsize=7)
    return figure_to_png(fig, Path(out_dir) / "contact_directions.png")


def write_perception_figures(ident, out_dir: str | os.PathLike) -> list[Path]:
    """Write all perception figures of an :class:`Identification` as PNG.

    Files: ``force.png`` (5.2), ``speed.png`` (5.4), ``bias.png`` (5.5),
    ``stiffness.png`` (5.6), ``damping.png`` (5.7), ``mass.png`` (F.1),
    ``output.png`` (5.8) and, when there is contact, ``contact_directions.png``
    (F.25-F.27).

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_force(ident, out), plot_speed(ident, out)]
    for blk in ("c", "K", "B", "M"):
        paths.append(plot_parameter_block(ident, blk, out))
    paths.append(plot_output(ident, out))
    p = plot_contact_directions(ident, out)
    if p is not None:
        paths.append(p)
    return paths
