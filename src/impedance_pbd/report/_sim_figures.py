"""Figures of simulations, laid out like the thesis's figures 5.2-5.3 and 5.9-5.21.

Solid lines are the simulated (link-side) signals, dash-dot lines the
references, as in the thesis.  Every ``plot_*`` function draws into a given
``fig`` (or ``ax``), or a new :class:`matplotlib.figure.Figure`, and returns
the Figure; the ``write_*`` functions save PNG files.  matplotlib is imported
lazily and no backend is selected.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.report._html import (
    axes_in,
    figure_to_png,
    finish_layout,
    styled,
    subplots_in,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from impedance_pbd.simulation import SimResult
    from impedance_pbd.thesis import Reproduction

__all__ = [
    "plot_joint_tracking",
    "plot_cartesian_tracking",
    "plot_cartesian_errors",
    "plot_reference_profile",
    "plot_contact_positions",
    "plot_contact_forces",
    "plot_contact_errors",
    "plot_force_and_phase",
    "result_overview_figures",
    "write_result_overview",
    "write_reproduction_figures",
]

_AX = tuple(AXIS_NAMES)


def _stride(n: int) -> int:
    return max(1, n // 4000)


def _force_components(ax, t, force, s) -> None:
    """f_x, f_y, f_z with distinct styles, so that coinciding traces stay visible.

    A component that is zero throughout is labelled so (it lies under another).
    """
    styles = (("-", 2.2, 0.55), ("-", 1.2, 1.0), ("--", 1.2, 1.0))
    peak = max(float(np.abs(force).max()), 1e-300)
    for i, a in enumerate(_AX):
        ls, lw, alpha = styles[i]
        zero = float(np.abs(force[:, i]).max()) <= 1e-9 * peak
        ax.plot(t, force[::s, i], f"C{i}", ls=ls, lw=lw, alpha=alpha,
                label=f"f_{a} (= 0)" if zero else f"f_{a}")


@styled
def plot_joint_tracking(result: SimResult, title: str = "", variants: dict | None = None,
                        fig: Figure | None = None) -> Figure:
    """Link positions and setpoints (left) and link errors (right), like Fig. 5.9/5.13.

    Parameters
    ----------
    result : SimResult
    title : str
    variants : dict of str to SimResult, optional
        Other runs whose errors are overlaid; a third column then shows
        ``|q - q_ref|`` on a log scale (the rest error).
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = _stride(result.n_samples)
    t = result.t[::s]
    ncol = 3 if variants else 2
    fig, axs = subplots_in(fig, (4.5 * ncol, 5), 2, ncol, sharex=True)
    runs = {"main": result, **(variants or {})}
    for j in range(2):
        axs[j, 0].plot(t, result.q[::s, j], "C0", label=f"q{j + 1}")
        axs[j, 0].plot(t, result.q_ref[::s, j], "C1-.", label=f"q{j + 1},ref")
        axs[j, 0].set_ylabel("rad")
        axs[j, 0].legend(loc="best", fontsize=7)
        for k, (lbl, r) in enumerate(runs.items()):
            c = "C0" if k == 0 else f"C{k + 1}"
            e = (r.q - r.q_ref)[::s, j]
            axs[j, 1].plot(r.t[::s], e, c, linewidth=1.0 if k == 0 else 0.8, label=lbl)
            if variants:
                axs[j, 2].semilogy(r.t[::s], np.maximum(np.abs(e), 1e-17), c, linewidth=0.8,
                                   label=lbl)
        axs[j, 1].set_ylabel(f"e{j + 1} [rad]")
        axs[j, 1].legend(loc="best", fontsize=7)
        if variants:
            axs[j, 2].set_ylabel(f"|e{j + 1}| [rad]")
            axs[j, 2].legend(loc="best", fontsize=7)
    for ax in axs[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title or "Link positions, references and errors")
    finish_layout(fig)
    return fig


@styled
def plot_cartesian_tracking(result: SimResult, title: str = "", axes: Sequence[str] = _AX,
                            fig: Figure | None = None) -> Figure:
    """End-effector positions and references per axis (Fig. 5.11/5.14/5.16/5.19).

    Parameters
    ----------
    result : SimResult
    title : str
    axes : sequence of {"x", "y", "z"}
        Axes shown, one row each.
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, axs = subplots_in(fig, (7, 1.9 * len(axes) + 0.6), len(axes), 1, sharex=True)
    axs = axs[:, 0]
    for ax, a in zip(axs, axes, strict=True):
        i = _AX.index(a)
        ax.plot(t, result.x[::s, i], "C0", label=a)
        ax.plot(t, result.x_ref[::s, i], "C1-.", label=f"{a}_ref")
        ax.set_ylabel(f"{a} [m]")
        ax.legend(loc="best", fontsize=7)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title or "End-effector positions and references")
    finish_layout(fig)
    return fig


@styled
def plot_cartesian_errors(result: SimResult, title: str = "", axes: Sequence[str] = _AX,
                          fig: Figure | None = None) -> Figure:
    """Link-side Cartesian errors ``Lambda(q) - x_ref`` (Fig. 5.12/5.15).

    Parameters
    ----------
    result : SimResult
    title : str
    axes : sequence of {"x", "y", "z"}
        Axes shown (the controlled ones: an uncontrolled axis has no reference).
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = _stride(result.n_samples)
    t = result.t[::s]
    e = result.x - result.x_ref
    fig, axs = subplots_in(fig, (7, 1.9 * len(axes) + 0.6), len(axes), 1, sharex=True)
    axs = axs[:, 0]
    for ax, a in zip(axs, axes, strict=True):
        i = _AX.index(a)
        ax.plot(t, e[::s, i] * 1e3, "C0")
        ax.set_ylabel(f"e_{a} [mm]")
        ax.set_title(f"max |e_{a}| = {np.abs(e[:, i]).max() * 1e3:.3f} mm", fontsize=8)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title or "End-effector tracking errors")
    finish_layout(fig)
    return fig


@styled
def plot_reference_profile(result: SimResult, axis: str = "x", fig: Figure | None = None) -> Figure:
    """Position, velocity and acceleration of the point-to-point reference (Fig. 5.10).

    Parameters
    ----------
    result : SimResult
    axis : {"x", "y", "z"}
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    i = _AX.index(axis)
    s = _stride(result.n_samples)
    t = result.t
    acc = np.gradient(result.xd_ref[:, i], t)
    fig, axs = subplots_in(fig, (7, 5.5), 3, 1, sharex=True)
    axs = axs[:, 0]
    for ax, y, lbl in zip(axs, (result.x_ref[:, i], result.xd_ref[:, i], acc),
                          (f"{axis}_ref [m]", "velocity [m/s]", "acceleration [m/s^2]"),
                          strict=True):
        ax.plot(t[::s], y[::s], "C0")
        ax.set_ylabel(lbl)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle("Point-to-point reference, 4th-order filter (5.4)")
    finish_layout(fig)
    return fig


@styled
def plot_contact_positions(result: SimResult, surface: float | None = None, normal_axis: str = "y",
                           title: str = "", fig: Figure | None = None) -> Figure:
    """Positions in the controlled directions with the surface (Fig. 5.16/5.19/5.3).

    Parameters
    ----------
    result : SimResult
    surface : float, optional
        Surface location along ``normal_axis``, m.
    normal_axis : {"x", "y", "z"}
    title : str
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, axs = subplots_in(fig, (7, 4.5), 2, 1, sharex=True)
    axs = axs[:, 0]
    for ax, a in zip(axs, ("x", normal_axis), strict=True):
        i = _AX.index(a)
        ax.plot(t, result.x[::s, i], "C0", label=a)
        ax.plot(t, result.x_ref[::s, i], "C1-.", label=f"{a}_ref")
        if a == normal_axis and surface is not None:
            ax.axhline(surface, color="0.5", linestyle=":", label="surface")
        ax.set_ylabel(f"{a} [m]")
        ax.legend(loc="best", fontsize=7)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title or "End-effector positions and references")
    finish_layout(fig)
    return fig


@styled
def plot_contact_forces(result: SimResult, desired: float | None = None, title: str = "",
                        ax: Axes | None = None) -> Figure:
    """Force on the environment and the desired force (Fig. 5.17/5.20).

    Parameters
    ----------
    result : SimResult
    desired : float, optional
        Desired force component, N (a horizontal line).
    title : str
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, ax = axes_in(ax, (7, 3))
    _force_components(ax, t, result.force, s)
    if desired is not None:
        ax.axhline(desired, color="C3", linestyle="-.", label="desired")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("N")
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title or "Force applied to the environment")
    return fig


@styled
def plot_contact_errors(result: SimResult, desired_force: float, tangential_axis: str = "x",
                        normal_axis: str = "y", title: str = "",
                        fig: Figure | None = None) -> Figure:
    """Tangential position error and normal force error (Fig. 5.18/5.21).

    Parameters
    ----------
    result : SimResult
    desired_force : float
        Desired force along ``normal_axis``, N.
    tangential_axis, normal_axis : {"x", "y", "z"}
    title : str
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = _stride(result.n_samples)
    t = result.t[::s]
    it, i_n = _AX.index(tangential_axis), _AX.index(normal_axis)
    fig, axs = subplots_in(fig, (7, 4.5), 2, 1, sharex=True)
    axs = axs[:, 0]
    axs[0].plot(t, (result.x - result.x_ref)[::s, it] * 1e3, "C0")
    axs[0].set_ylabel(f"e_{tangential_axis} [mm]")
    axs[1].plot(t, result.force[::s, i_n] - desired_force, "C0")
    axs[1].set_ylabel(f"f_{normal_axis} - f_des [N]")
    axs[1].set_xlabel("t [s]")
    axs[1].set_ylim(np.percentile(result.force[:, i_n] - desired_force, [1, 99]) * 1.2
                    + np.array([-0.1, 0.1]))
    fig.suptitle(title or "Position error (unconstrained) and force error (constrained)")
    finish_layout(fig)
    return fig


@styled
def plot_force_and_phase(result: SimResult, title: str = "", fig: Figure | None = None) -> Figure:
    """Force on the environment with the hysteresis switch and gain blend (Fig. 5.2).

    Parameters
    ----------
    result : SimResult
    title : str
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, axs = subplots_in(fig, (7, 4.5), 2, 1, sharex=True,
                           gridspec_kw={"height_ratios": [3, 1]})
    axs = axs[:, 0]
    _force_components(axs[0], t, result.force, s)
    axs[0].set_ylabel("N")
    axs[0].legend(loc="best", fontsize=7)
    axs[1].plot(t, result.phase[::s], "C3", drawstyle="steps-post", label="Q")
    axs[1].plot(t, result.gain_blend[::s], "C0", label="s (5.1)")
    axs[1].set_ylim(-0.1, 1.1)
    axs[1].set_yticks([0, 1], ["0 free", "1 contact"])
    axs[1].set_ylabel("phase")
    axs[1].set_xlabel("t [s]")
    axs[1].legend(loc="best", fontsize=7)
    fig.suptitle(title or "End-effector force and contact phase")
    finish_layout(fig)
    return fig


def result_overview_figures(result: SimResult, axes: Sequence[str] = _AX) -> dict:
    """Figures for any simulation: positions, errors, forces (if any), joints.

    Parameters
    ----------
    result : SimResult
    axes : sequence of {"x", "y", "z"}
        The controlled (or referenced) Cartesian axes; the error figure shows
        only these, since an uncontrolled axis has no meaningful reference.

    Returns
    -------
    dict of str to matplotlib Figure
        By file name: ``positions.png``, ``errors.png``, ``forces.png`` (with
        contact), ``joints.png`` (with a joint reference).
    """
    axes = tuple(axes)
    figs = {"positions.png": plot_cartesian_tracking(result),
            "errors.png": plot_cartesian_errors(
                result, f"End-effector tracking errors (controlled axes {', '.join(axes)})",
                axes=axes)}
    if np.any(result.normal_force > 0):
        figs["forces.png"] = plot_force_and_phase(result)
    if np.any(result.q_ref != 0):
        figs["joints.png"] = plot_joint_tracking(result)
    return figs


def write_result_overview(result: SimResult, out_dir: str | os.PathLike,
                          axes: Sequence[str] = _AX) -> list[Path]:
    """Save :func:`result_overview_figures` as PNG in ``out_dir``.

    Parameters
    ----------
    result : SimResult
    out_dir : path
    axes : sequence of {"x", "y", "z"}
        The controlled Cartesian axes.

    Returns
    -------
    list of Path
    """
    return [figure_to_png(f, Path(out_dir) / n)
            for n, f in result_overview_figures(result, axes).items()]


def _reproduction_figures(rep) -> dict:
    r = rep.runs["main"]
    name = rep.name
    if name == "thesis-5.2-setpoint":
        return {"fig_5_9.png": plot_joint_tracking(
            r, "Fig. 5.9: setpoint regulation, joint impedance without torque feedback",
            variants={"plain g(theta)": rep.runs["plain"],
                      "plain g(theta), theta_ref = q_d": rep.runs["plain_no_offset"]})}
    if name == "thesis-5.2-cartesian":
        return {"fig_5_10.png": plot_reference_profile(r),
                "fig_5_11.png": plot_cartesian_tracking(
                    r, "Fig. 5.11: Cartesian impedance, positions"),
                "fig_5_12.png": plot_cartesian_errors(
                    r, "Fig. 5.12: Cartesian impedance, tracking errors")}
    if name == "thesis-5.2-joint-approx":
        return {"fig_5_13.png": plot_joint_tracking(
                    r, "Fig. 5.13: joint-space approximation (4.30), joints"),
                "fig_5_14.png": plot_cartesian_tracking(
                    r, "Fig. 5.14: joint-space approximation, positions"),
                "fig_5_15.png": plot_cartesian_errors(
                    r, "Fig. 5.15: joint-space approximation, errors")}
    if name in ("thesis-5.2-press", "thesis-5.2-slide"):
        f, a, b = ("5.16", "5.17", "5.18") if name.endswith("press") else ("5.19", "5.20",
                                                                          "5.21")
        des = -10.0  # f_y of the force on the environment: 10 N into the surface (-y)
        return {f"fig_{f.replace('.', '_')}.png": plot_contact_positions(
                    r, 0.49497, title=f"Fig. {f}: end-effector positions"),
                f"fig_{a.replace('.', '_')}.png": plot_contact_forces(
                    r, des, title=f"Fig. {a}: force on the environment"),
                f"fig_{b.replace('.', '_')}.png": plot_contact_errors(
                    r, des, title=f"Fig. {b}: position and force errors")}
    if name == "thesis-5.1":
        figs = {"fig_5_2.png": plot_force_and_phase(
                    r, "Fig. 5.2: end-effector force and contact phase"),
                "fig_5_3.png": plot_contact_positions(
                    r, 0.49497, title="Fig. 5.3: end-effector positions and references")}
        ident = getattr(rep, "identification", None)
        if ident is not None:
            from impedance_pbd.report._perception_figures import perception_figures

            figs.update({f"{k}.png": v for k, v in perception_figures(ident).items()})
        return figs
    return result_overview_figures(r)


def write_reproduction_figures(rep: Reproduction, out_dir: str | os.PathLike) -> list[Path]:
    """Save the PNG figures of a :class:`~impedance_pbd.scenarios.Reproduction`.

    Parameters
    ----------
    rep : Reproduction
    out_dir : path

    Returns
    -------
    list of Path
    """
    return [figure_to_png(f, Path(out_dir) / n) for n, f in _reproduction_figures(rep).items()]
