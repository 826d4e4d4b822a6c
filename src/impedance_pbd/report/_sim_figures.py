"""Figures of simulations, laid out like the thesis's figures 5.2-5.3 and 5.9-5.21.

Solid lines are the simulated (link-side) signals, dash-dot lines the
references, as in the thesis.  matplotlib is imported lazily (Agg backend).
Every function writes one PNG into ``out_dir`` and returns its path.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = [
    "plot_joint_tracking",
    "plot_cartesian_tracking",
    "plot_cartesian_errors",
    "plot_reference_profile",
    "plot_contact_positions",
    "plot_contact_forces",
    "plot_contact_errors",
    "plot_force_and_phase",
    "plot_result_overview",
    "write_reproduction_figures",
]

_AX = ("x", "y", "z")


def _stride(n: int) -> int:
    return max(1, n // 4000)


def _save(fig, out_dir, name: str) -> Path:
    from impedance_pbd.report._html import figure_to_png

    return figure_to_png(fig, Path(out_dir) / name)


def plot_joint_tracking(result, out_dir, name: str = "fig_5_9.png", title: str = "",
                        variants: dict | None = None) -> Path:
    """Link positions and setpoints (left) and link errors (right), like Fig. 5.9/5.13.

    ``variants`` maps a label to another SimResult; their errors are overlaid
    and a third column shows ``|q - q_ref|`` on a log scale (the rest error).
    """
    from impedance_pbd.report._html import mpl

    plt = mpl()
    s = _stride(result.n_samples)
    t = result.t[::s]
    ncol = 3 if variants else 2
    fig, axs = plt.subplots(2, ncol, figsize=(4.5 * ncol, 5), sharex=True)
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
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_cartesian_tracking(result, out_dir, name: str, title: str = "",
                            axes=_AX) -> Path:
    """End-effector positions and references per axis (Fig. 5.11/5.14/5.16/5.19)."""
    from impedance_pbd.report._html import mpl

    plt = mpl()
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, axs = plt.subplots(len(axes), 1, figsize=(7, 1.9 * len(axes) + 0.6), sharex=True)
    axs = np.atleast_1d(axs)
    for ax, a in zip(axs, axes, strict=True):
        i = _AX.index(a)
        ax.plot(t, result.x[::s, i], "C0", label=a)
        ax.plot(t, result.x_ref[::s, i], "C1-.", label=f"{a}_ref")
        ax.set_ylabel(f"{a} [m]")
        ax.legend(loc="best", fontsize=7)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title or "End-effector positions and references")
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_cartesian_errors(result, out_dir, name: str, title: str = "", axes=_AX) -> Path:
    """Link-side Cartesian errors ``Lambda(q) - x_ref`` (Fig. 5.12/5.15)."""
    from impedance_pbd.report._html import mpl

    plt = mpl()
    s = _stride(result.n_samples)
    t = result.t[::s]
    e = result.x - result.x_ref
    fig, axs = plt.subplots(len(axes), 1, figsize=(7, 1.9 * len(axes) + 0.6), sharex=True)
    axs = np.atleast_1d(axs)
    for ax, a in zip(axs, axes, strict=True):
        i = _AX.index(a)
        ax.plot(t, e[::s, i] * 1e3, "C0")
        ax.set_ylabel(f"e_{a} [mm]")
        ax.set_title(f"max |e_{a}| = {np.abs(e[:, i]).max() * 1e3:.3f} mm", fontsize=8)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title or "End-effector tracking errors")
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_reference_profile(result, out_dir, name: str = "fig_5_10.png", axis: str = "x") -> Path:
    """Position, velocity and acceleration of the point-to-point reference (Fig. 5.10)."""
    from impedance_pbd.report._html import mpl

    plt = mpl()
    i = _AX.index(axis)
    s = _stride(result.n_samples)
    t = result.t
    acc = np.gradient(result.xd_ref[:, i], t)
    fig, axs = plt.subplots(3, 1, figsize=(7, 5.5), sharex=True)
    for ax, y, lbl in zip(axs, (result.x_ref[:, i], result.xd_ref[:, i], acc),
                          (f"{axis}_ref [m]", "velocity [m/s]", "acceleration [m/s^2]"),
                          strict=True):
        ax.plot(t[::s], y[::s], "C0")
        ax.set_ylabel(lbl)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle("Point-to-point reference, 4th-order filter (5.4)")
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_contact_positions(result, out_dir, name: str, surface: float | None = None,
                           normal_axis: str = "y", title: str = "") -> Path:
    """Positions in the controlled directions with the surface (Fig. 5.16/5.19/5.3)."""
    from impedance_pbd.report._html import mpl

    plt = mpl()
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, axs = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True)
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
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_contact_forces(result, out_dir, name: str, desired: float | None = None,
                        title: str = "") -> Path:
    """Force on the environment and the desired force (Fig. 5.17/5.20)."""
    from impedance_pbd.report._html import mpl

    plt = mpl()
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, ax = plt.subplots(figsize=(7, 3))
    for i, a in enumerate(_AX):
        ax.plot(t, result.force[::s, i], f"C{i}", label=f"f_{a}")
    if desired is not None:
        ax.axhline(desired, color="C3", linestyle="-.", label="desired")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("N")
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title or "Force applied to the environment")
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_contact_errors(result, out_dir, name: str, desired_force: float,
                        tangential_axis: str = "x", normal_axis: str = "y",
                        title: str = "") -> Path:
    """Tangential position error and normal force error (Fig. 5.18/5.21)."""
    from impedance_pbd.report._html import mpl

    plt = mpl()
    s = _stride(result.n_samples)
    t = result.t[::s]
    it, i_n = _AX.index(tangential_axis), _AX.index(normal_axis)
    fig, axs = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True)
    axs[0].plot(t, (result.x - result.x_ref)[::s, it] * 1e3, "C0")
    axs[0].set_ylabel(f"e_{tangential_axis} [mm]")
    axs[1].plot(t, result.force[::s, i_n] - desired_force, "C0")
    axs[1].set_ylabel(f"f_{normal_axis} - f_des [N]")
    axs[1].set_xlabel("t [s]")
    axs[1].set_ylim(np.percentile(result.force[:, i_n] - desired_force, [1, 99]) * 1.2
                    + np.array([-0.1, 0.1]))
    fig.suptitle(title or "Position error (unconstrained) and force error (constrained)")
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_force_and_phase(result, out_dir, name: str = "fig_5_2.png", title: str = "") -> Path:
    """Force on the environment with the hysteresis switch and gain blend (Fig. 5.2)."""
    from impedance_pbd.report._html import mpl

    plt = mpl()
    s = _stride(result.n_samples)
    t = result.t[::s]
    fig, axs = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True,
                            gridspec_kw={"height_ratios": [3, 1]})
    for i, a in enumerate(_AX):
        axs[0].plot(t, result.force[::s, i], f"C{i}", label=f"f_{a}")
    axs[0].set_ylabel("N")
    axs[0].legend(loc="best", fontsize=7)
    axs[1].plot(t, result.phase[::s], "C3", drawstyle="steps-post", label="Q")
    axs[1].plot(t, result.gain_blend[::s], "C0", label="s (5.1)")
    axs[1].set_ylabel("phase")
    axs[1].set_xlabel("t [s]")
    axs[1].legend(loc="best", fontsize=7)
    fig.suptitle(title or "End-effector force and contact phase")
    fig.tight_layout()
    return _save(fig, out_dir, name)


def plot_result_overview(result, out_dir) -> list[Path]:
    """Figures for any simulation: positions, errors, forces (if any), joints."""
    paths = [plot_cartesian_tracking(result, out_dir, "positions.png"),
             plot_cartesian_errors(result, out_dir, "errors.png")]
    if np.any(result.normal_force > 0):
        paths.append(plot_force_and_phase(result, out_dir, "forces.png"))
    if np.any(result.q_ref != 0):
        paths.append(plot_joint_tracking(result, out_dir, "joints.png"))
    return paths


def write_reproduction_figures(rep, out_dir: str | os.PathLike) -> list[Path]:
    """The PNG figures of a :class:`~impedance_pbd.scenarios._reproduce.Reproduction`."""
    r = rep.runs["main"]
    name = rep.name
    if name == "thesis-5.2-setpoint":
        return [plot_joint_tracking(
            r, out_dir, "fig_5_9.png",
            "Fig. 5.9: setpoint regulation, joint impedance without torque feedback",
            variants={"plain g(theta)": rep.runs["plain"],
                      "plain g(theta), theta_ref = q_d": rep.runs["plain_no_offset"]})]
    if name == "thesis-5.2-cartesian":
        return [plot_reference_profile(r, out_dir, "fig_5_10.png"),
                plot_cartesian_tracking(r, out_dir, "fig_5_11.png",
                                        "Fig. 5.11: Cartesian impedance, positions"),
                plot_cartesian_errors(r, out_dir, "fig_5_12.png",
                                      "Fig. 5.12: Cartesian impedance, tracking errors")]
    if name == "thesis-5.2-joint-approx":
        return [plot_joint_tracking(r, out_dir, "fig_5_13.png",
                                    "Fig. 5.13: joint-space approximation (4.30), joints"),
                plot_cartesian_tracking(r, out_dir, "fig_5_14.png",
                                        "Fig. 5.14: joint-space approximation, positions"),
                plot_cartesian_errors(r, out_dir, "fig_5_15.png",
                                      "Fig. 5.15: joint-space approximation, errors")]
    if name in ("thesis-5.2-press", "thesis-5.2-slide"):
        f, a, b = ("5.16", "5.17", "5.18") if name.endswith("press") else ("5.19", "5.20",
                                                                          "5.21")
        des = -10.0  # f_y of the force on the environment: 10 N into the surface (-y)
        return [plot_contact_positions(r, out_dir, f"fig_{f.replace('.', '_')}.png", 0.49497,
                                       title=f"Fig. {f}: end-effector positions"),
                plot_contact_forces(r, out_dir, f"fig_{a.replace('.', '_')}.png", des,
                                    title=f"Fig. {a}: force on the environment"),
                plot_contact_errors(r, out_dir, f"fig_{b.replace('.', '_')}.png", des,
                                    title=f"Fig. {b}: position and force errors")]
    if name == "thesis-5.1":
        paths = [plot_force_and_phase(r, out_dir, "fig_5_2.png",
                                      "Fig. 5.2: end-effector force and contact phase"),
                 plot_contact_positions(r, out_dir, "fig_5_3.png", 0.49497,
                                        title="Fig. 5.3: end-effector positions and references")]
        ident = getattr(rep, "identification", None)
        if ident is not None:
            from impedance_pbd.report._perception_figures import write_perception_figures

            paths += write_perception_figures(ident, out_dir)
        return paths
    return plot_result_overview(r, out_dir)
