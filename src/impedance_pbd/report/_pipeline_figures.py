"""Figures and the HTML report of the demonstration pipeline (``impedance-pbd demo``).

The ``plot_*`` functions return :class:`matplotlib.figure.Figure` objects (drawn
into a given ``fig``/``ax`` or a new figure, never through pyplot); the
``interactive_*`` functions return plotly figures for the report's zoomable time
series; :func:`write_pipeline_report` saves the PNGs and writes ``report.html``.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd._geometry import AXIS_NAMES
from impedance_pbd.report._html import (
    HtmlReport,
    figure_to_png,
    inch_layout,
    legend_below,
    legend_right,
    styled,
    subplots_in,
)
from impedance_pbd.report._plotly import (
    MAX_POINTS,
    as_figure,
    decimate,
    finish,
    hline,
    line_trace,
    row_spans,
    subplot_grid,
)

if TYPE_CHECKING:
    import plotly.graph_objects as go
    from matplotlib.figure import Figure

    from impedance_pbd.pipeline import ReplayOutcome, TaskResult

__all__ = ["plot_demonstration", "plot_replay", "plot_stiffness_schedule", "plot_errors",
           "interactive_demonstration", "interactive_identification", "interactive_replay",
           "render_figures", "write_pipeline_report", "FigureDrawing"]

_log = logging.getLogger("impedance_pbd.report")

_COLORS = {"demo": "0.25", "replay": "tab:blue", "ref": "tab:orange"}


def _ax_names(axes) -> list[str]:
    return [AXIS_NAMES[i] for i in axes]


def _contact_lines(ax, plan) -> None:
    for c in plan.contacts:
        for tt in (c["start"], c["end"]):
            ax.axvline(tt, color="k", ls=":", lw=0.8)


@styled
def plot_demonstration(result: TaskResult, fig: Figure | None = None) -> Figure:
    """Demonstrated positions (controlled axes), hand path and normal force.

    Parameters
    ----------
    result : TaskResult
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    log, plan = result.log, result.plan
    axes = plan.controlled_axes
    n_true = np.asarray(result.replays[0].environment.plane.normal)
    fig, ax = subplots_in(fig, (9, 2.2 * (len(axes) + 1)), len(axes) + 1, 1, sharex=True,
                          constrained=False)
    ax = ax[:, 0]
    demo = result.demonstration
    for k, a in enumerate(axes):
        ax[k].plot(log.t, log.position[:, a], color=_COLORS["demo"], lw=1, label="measured")
        if demo is not None:
            ax[k].plot(demo.hand.t, demo.hand.position[:, a], color="tab:green", lw=0.8,
                       ls="--", label="virtual hand")
        ax[k].set_ylabel(f"{'xyz'[a]} [m]")
        _contact_lines(ax[k], plan)
    legend_right(ax[0], fontsize=8)
    fn = -(log.force @ n_true)
    ax[-1].plot(log.t, fn, color=_COLORS["demo"], lw=0.8)
    ax[-1].set_ylabel("normal force [N]")
    ax[-1].set_xlabel("time [s]")
    _contact_lines(ax[-1], plan)
    ax[0].set_title("Demonstration (dotted: identified constrained phase)")
    inch_layout(fig, left=0.85, right=1.3, bottom=0.5, top=0.3, hspace=0.25)
    return fig


@styled
def plot_replay(result: TaskResult, outcome: ReplayOutcome, fig: Figure | None = None) -> Figure:
    """Replayed vs demonstrated positions and normal force on one surface.

    The contact phase Q of the hysteresis switch (0 free, 1 constrained) is on
    the right axis of the force panel and in its legend.

    Parameters
    ----------
    result : TaskResult
    outcome : ReplayOutcome
        One of ``result.replays``.
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    log, plan, sim = result.log, result.plan, outcome.sim
    axes = plan.controlled_axes
    n = np.asarray(outcome.environment.plane.normal)
    fig, ax = subplots_in(fig, (9, 2.2 * (len(axes) + 1) + 0.3), len(axes) + 1, 1, sharex=True,
                          constrained=False)
    ax = ax[:, 0]
    for k, a in enumerate(axes):
        ax[k].plot(log.t, log.position[:, a], color=_COLORS["demo"], lw=1, label="demonstrated")
        ax[k].plot(sim.t, sim.x_ref[:, a], color=_COLORS["ref"], lw=0.8, ls="--",
                   label="setpoint (F.4)")
        ax[k].plot(sim.t, sim.x[:, a], color=_COLORS["replay"], lw=1, label="replayed")
        ax[k].set_ylabel(f"{'xyz'[a]} [m]")
        _contact_lines(ax[k], plan)
    ax[-1].plot(log.t, -(log.force @ n), color=_COLORS["demo"], lw=0.8, label="demonstrated")
    ax[-1].plot(sim.t, sim.normal_force, color=_COLORS["replay"], lw=1, label="replayed")
    if outcome.predicted_force is not None:
        ax[-1].axhline(outcome.predicted_force, color="tab:red", ls="-.", lw=0.8,
                       label="predicted (6.7)")
    ax2 = ax[-1].twinx()
    ax2.plot(sim.t, sim.phase, color="tab:purple", lw=0.7, alpha=0.7,
             drawstyle="steps-post", label="phase Q (right)")
    ax2.set_ylabel("phase Q (0 free, 1 contact)", color="tab:purple")
    ax2.set_ylim(-0.05, 1.05)
    ax2.set_yticks([0, 1])
    ax2.grid(False)
    ax[-1].set_ylabel("normal force [N]")
    ax[-1].set_xlabel("time [s]")
    h0, l0 = ax[0].get_legend_handles_labels()
    h1, l1 = ax[-1].get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    extra = [(h, lb) for h, lb in zip(h1 + h2, l1 + l2, strict=True) if lb not in l0]
    handles = h0 + [h for h, _ in extra]
    legend_below(fig, handles, l0 + [lb for _, lb in extra], ncol=len(handles), fontsize=8)
    ax[0].set_title(f"Replay on the {outcome.perturbation.name} surface")
    inch_layout(fig, left=0.85, right=0.75, bottom=0.8, top=0.3, hspace=0.25)
    return fig


@styled
def plot_stiffness_schedule(result: TaskResult, fig: Figure | None = None) -> Figure:
    """The plan's K_x(t) entries and the replay's gain blend.

    Parameters
    ----------
    result : TaskResult
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plan = result.plan
    axes = plan.controlled_axes
    fig, ax = subplots_in(fig, (9, 4.4), 2, 1, sharex=True, constrained=False)
    ax = ax[:, 0]
    for i in axes:
        for j in axes:
            if i <= j:
                ax[0].plot(plan.t, plan.stiffness[:, i, j],
                           label=f"K_{'xyz'[i]}{'xyz'[j]}")
    ax[0].set_ylabel("planned stiffness [N/m]")
    legend_right(ax[0], fontsize=8)
    sim = result.replays[0].sim
    ax[1].plot(sim.t, sim.phase, label="hysteresis Q", lw=0.8)
    ax[1].plot(sim.t, sim.gain_blend, label="gain blend (5.1)", lw=1)
    ax[1].plot(plan.t, plan.phase, label="plan phase", lw=0.8, ls="--")
    ax[1].set_ylabel("constrained-motion share")
    ax[1].set_ylim(-0.05, 1.05)
    ax[1].set_xlabel("time [s]")
    legend_right(ax[1], fontsize=8)
    for a in ax:
        _contact_lines(a, plan)
    ax[0].set_title("Stiffness schedule (F.3) and contact-transition control")
    inch_layout(fig, left=0.85, right=1.55, bottom=0.5, top=0.3, hspace=0.25)
    return fig


def _replay_errors(result, outcome, pos, frc):
    """Time, tangential position error (m) and normal force error (N) of one replay."""
    log, plan = result.log, result.plan
    sim = outcome.sim
    m = min(sim.t.size, log.t.size)
    n = np.asarray(outcome.environment.plane.normal)
    P_t = np.eye(3) - np.outer(n, n)
    sel = np.zeros(3)
    sel[list(plan.controlled_axes)] = 1.0
    dx = ((sim.x[:m] - pos[:m]) * sel) @ P_t.T
    return sim.t[:m], np.linalg.norm(dx, axis=1), sim.normal_force[:m] + frc[:m] @ n


@styled
def plot_errors(result: TaskResult, fig: Figure | None = None) -> Figure:
    """Tangential position error and normal force error of every replay.

    Parameters
    ----------
    result : TaskResult
    fig : matplotlib Figure, optional
        An empty figure to draw into; a new one when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from impedance_pbd.pipeline._design import smooth_demonstration

    ds = result.task.design  # the filters the evaluation used (summary.json agrees)
    pos, frc = smooth_demonstration(result.log, ds.position_filter_hz, ds.force_filter_hz)
    fig, ax = subplots_in(fig, (9, 4.6), 2, 1, sharex=True, constrained=False)
    ax = ax[:, 0]
    for o in result.replays:
        t, ep, ef = _replay_errors(result, o, pos, frc)
        ax[0].plot(t, 1e3 * ep, lw=0.8, label=o.perturbation.name)
        ax[1].plot(t, ef, lw=0.8, label=o.perturbation.name)
    ax[0].set_ylabel("tangential error [mm]")
    ax[1].set_ylabel("force error [N]")
    ax[1].set_xlabel("time [s]")
    legend_right(ax[0], fontsize=8)
    for a in ax:
        _contact_lines(a, result.plan)
    ax[0].set_title("Replay errors against the demonstration")
    inch_layout(fig, left=0.85, right=1.1, bottom=0.5, top=0.3, hspace=0.25)
    return fig


# --------------------------------------------------------------------------- plotly
# The interactive figures are plain specs (impedance_pbd.report._plotly): the report
# embeds their JSON; the public interactive_* functions return plotly Figures of them.

_MAX_POINTS = MAX_POINTS
_decimate = decimate
_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#8c564b")


def _shade_contacts(plan, rows: int) -> list[dict]:
    return [sh for c in plan.contacts
            for sh in row_spans(rows, "rect", c["start"], c["end"],
                                fillcolor="rgba(120,120,120,0.10)", line={"width": 0},
                                layer="below")]


def demonstration_spec(result: TaskResult) -> dict:
    """The spec of :func:`interactive_demonstration` (:mod:`~impedance_pbd.report._plotly`)."""
    log, plan = result.log, result.plan
    axes = plan.controlled_axes
    n_true = np.asarray(result.replays[0].environment.plane.normal)
    rows = len(axes) + 1
    layout = subplot_grid(rows, 0.04)
    data = []
    demo = result.demonstration
    for k, a in enumerate(axes):
        data.append(line_trace(log.t, log.position[:, a], "measured", "#404040", row=k + 1,
                               show=k == 0))
        if demo is not None:
            data.append(line_trace(demo.hand.t, demo.hand.position[:, a], "virtual hand",
                                   "#2ca02c", row=k + 1, dash="dash", width=1, show=k == 0))
        layout[_yaxis(k + 1)]["title"] = {"text": f"{'xyz'[a]} [m]"}
    data.append(line_trace(log.t, -(log.force @ n_true), "normal force", "#404040", row=rows,
                           width=1))
    layout[_yaxis(rows)]["title"] = {"text": "normal force [N]"}
    layout[_xaxis(rows)]["title"] = {"text": "time [s]"}
    return finish(data, layout, "Demonstration (gray: identified constrained phase)",
                  220 * rows + 60, _shade_contacts(plan, rows))


def _xaxis(row: int) -> str:
    return "xaxis" if row == 1 else f"xaxis{row}"


def _yaxis(row: int) -> str:
    return "yaxis" if row == 1 else f"yaxis{row}"


def interactive_demonstration(result: TaskResult) -> go.Figure:
    """Zoomable demonstration: positions per controlled axis, hand path, normal force.

    Parameters
    ----------
    result : TaskResult

    Returns
    -------
    plotly.graph_objects.Figure
        Gray bands: the identified constrained phases.
    """
    return as_figure(demonstration_spec(result))


def _band_traces(rec, a: int, b: int, row: int, first: bool) -> list[dict]:
    """Recursive estimate of ``K_ab`` and its band ``theta +- sigma`` (fill between)."""
    th = rec.theta_I[:, 1 + a, b]
    sg = rec.sigma_I[:, 1 + a, b]
    tt, lo = decimate(rec.t, th - sg)
    _, hi = decimate(rec.t, th + sg)
    return [line_trace(tt, hi, "theta + sigma", "rgba(0,0,0,0)", row=row, width=0,
                       group="band", show=False, decimated=False, hoverinfo="skip"),
            line_trace(tt, lo, "uncertainty +- sigma", "rgba(0,0,0,0)", row=row, width=0,
                       group="band", show=first, decimated=False, fill="tonexty",
                       fillcolor="rgba(150,150,150,0.45)"),
            line_trace(rec.t, th, "recursive", "#1f77b4", row=row, width=1, show=first)]


def identification_spec(result: TaskResult) -> dict:
    """The spec of :func:`interactive_identification`."""
    ident = result.identification
    rec, est_params = ident.recursive, ident.params
    d = est_params.n_axes
    letters = [AXIS_NAMES[a] for a in est_params.axes]
    pairs = [(a, b) for a in range(d) for b in range(d)]
    rows = 1 + len(pairs)
    layout = subplot_grid(rows, 0.03)
    data = [line_trace(ident.time, ident.force[:, b], f"f_{letters[b]}", _PALETTE[b + 1],
                       width=1) for b in range(d)]
    shapes = []
    if est_params.detector == "threshold":
        shapes.append(hline(est_params.force_threshold, line={"color": "#d62728", "dash": "dash",
                                                       "width": 1}))
    layout["yaxis"]["title"] = {"text": "force [N]"}
    # every one of segs has a batch estimate (s.batch below is not None)
    segs = [s for s in ident.segments if s.batch is not None and s.in_contact]
    for r, (a, b) in enumerate(pairs, start=2):
        th = rec.theta_I[:, 1 + a, b]
        data += _band_traces(rec, a, b, r, r == 2)
        bvals = [float(s.batch.theta_I[1 + a, b]) for s in segs]  # type: ignore[union-attr]
        for k, (s, val) in enumerate(zip(segs, bvals, strict=True)):
            data.append(line_trace(np.array([s.start_time, s.end_time]), np.array([val, val]),
                                   "batch", "#d62728", row=r, dash="dashdot", width=2,
                                   show=r == 2 and k == 0, decimated=False))
        if np.isfinite(th).any():
            pts = [*np.percentile(th[np.isfinite(th)], [2.0, 98.0]).tolist(), *bvals]
            span = max(max(pts) - min(pts), 1e-9 + 0.1 * abs(max(pts)))
            layout[_yaxis(r)]["range"] = [min(pts) - 0.2 * span, max(pts) + 0.2 * span]
        layout[_yaxis(r)]["title"] = {"text": f"K_{letters[a]}{letters[b]} [N/m]"}
    shapes += [sh for dsc in ident.discontinuities
               for sh in row_spans(rows, "line", dsc.onset_time, dsc.onset_time,
                                   line={"color": "black", "dash": "dot", "width": 1})]
    layout[_xaxis(rows)]["title"] = {"text": "time [s]"}
    return finish(data, layout, f"Identification: recursive stiffness estimates (K_ab = "
                                f"dF_b/dp_a, A = {est_params.A:g}); dotted: discontinuities",
                  200 * rows + 60, shapes)


def interactive_identification(result: TaskResult) -> go.Figure:
    """Zoomable recursive estimates of K (and the force) with their uncertainty bands.

    Parameters
    ----------
    result : TaskResult

    Returns
    -------
    plotly.graph_objects.Figure
        One row for the force components, one per stiffness element ``K_ab``:
        the recursive estimate, the band ``theta +- sigma``, the batch estimate
        per contact segment; dotted lines at the discontinuities' onsets.
    """
    return as_figure(identification_spec(result))


def replay_spec(result: TaskResult, outcome: ReplayOutcome) -> dict:
    """The spec of :func:`interactive_replay`."""
    log, plan, sim = result.log, result.plan, outcome.sim
    axes = plan.controlled_axes
    n = np.asarray(outcome.environment.plane.normal)
    rows = len(axes) + 2
    layout = subplot_grid(rows, 0.04, [1.0] * (rows - 1) + [0.4])
    data = []
    for k, a in enumerate(axes):
        first = k == 0
        data += [line_trace(log.t, log.position[:, a], "demonstrated", "#404040", row=k + 1,
                            show=first),
                 line_trace(sim.t, sim.x_ref[:, a], "setpoint (F.4)", "#ff7f0e", row=k + 1,
                            dash="dash", width=1, show=first),
                 line_trace(sim.t, sim.x[:, a], "replayed", "#1f77b4", row=k + 1, show=first)]
        layout[_yaxis(k + 1)]["title"] = {"text": f"{'xyz'[a]} [m]"}
    r = len(axes) + 1
    data += [line_trace(log.t, -(log.force @ n), "demonstrated", "#404040", row=r, width=1,
                        show=False),
             line_trace(sim.t, sim.normal_force, "replayed", "#1f77b4", row=r, show=False)]
    if outcome.predicted_force is not None:
        data.append(line_trace(np.array([float(sim.t[0]), float(sim.t[-1])]),
                               np.array([outcome.predicted_force] * 2), "predicted (6.7)",
                               "#d62728", row=r, dash="dashdot", width=1, decimated=False))
    layout[_yaxis(r)]["title"] = {"text": "normal force [N]"}
    data += [line_trace(sim.t, sim.phase, "phase Q", "#9467bd", row=rows, width=1, shape="hv"),
             line_trace(sim.t, sim.gain_blend, "gain blend (5.1)", "#17becf", row=rows,
                        width=1)]
    layout[_yaxis(rows)].update(title={"text": "phase"}, range=[-0.05, 1.05], tickvals=[0, 1])
    layout[_xaxis(rows)]["title"] = {"text": "time [s]"}
    peak = getattr(getattr(outcome.evaluation, "impact", None), "peak", None)
    title = f"Replay on the {outcome.perturbation.name} surface"
    if peak is not None and math.isfinite(peak):
        title += f" (impact peak {peak:.3g} N: zoom in at touch-down)"
    return finish(data, layout, title, 200 * rows + 80)


def interactive_replay(result: TaskResult, outcome: ReplayOutcome) -> go.Figure:
    """Zoomable replay on one surface: positions, setpoints, normal force, phase.

    Parameters
    ----------
    result : TaskResult
    outcome : ReplayOutcome

    Returns
    -------
    plotly.graph_objects.Figure
    """
    return as_figure(replay_spec(result, outcome))


def _fmt(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v * scale:.{digits}g}"


def _c8_replay(summary: dict) -> str | None:
    """The replay compared with the thesis's C8: the lowered surface when there is one."""
    reps = summary.get("replays", {})
    if "lowered" in reps:
        return "lowered"
    return "nominal" if "nominal" in reps else next(iter(reps), None)


# The figures of the report, by file stem, in the report's order, drawn (when
# parallel) in forked worker processes that inherit the result from here.
_JOB: dict = {}


# The PNG figures that the report also shows as interactive (plotly) figures:
# drawn only when asked for or when the report has no interactive figures.
_INTERACTIVE_TWINS = ("demonstration", "replay_")


def _is_twin(stem: str) -> bool:
    return stem == _INTERACTIVE_TWINS[0] or stem.startswith(_INTERACTIVE_TWINS[1])


def _figure_makers(result, twins: bool = True) -> dict:
    """File stem -> a function drawing that PNG figure of the report (None: no figure);
    without ``twins``, leaving out those shown interactively (:data:`_INTERACTIVE_TWINS`)."""
    from impedance_pbd.report._perception_figures import (
        _BLOCKS,
        plot_contact_directions,
        plot_force,
        plot_output,
        plot_parameter_block,
        plot_speed,
    )

    ident = result.identification
    makers: dict[str, Callable[..., Any]] = {"demonstration": lambda: plot_demonstration(result),
              "force": lambda: plot_force(ident), "speed": lambda: plot_speed(ident)}
    for blk in ("c", "K", "B", "M"):
        makers[_BLOCKS[blk][0]] = lambda blk=blk: plot_parameter_block(ident, blk)
    makers["output"] = lambda: plot_output(ident)
    makers["contact_directions"] = lambda: plot_contact_directions(ident)
    makers["stiffness_schedule"] = lambda: plot_stiffness_schedule(result)
    makers["errors"] = lambda: plot_errors(result)
    for o in result.replays:
        makers[f"replay_{o.perturbation.name}"] = lambda o=o: plot_replay(result, o)
    if not twins:
        makers = {s: f for s, f in makers.items() if not _is_twin(s)}
    return makers


def _render(stem: str) -> bytes | None:
    """PNG bytes of one figure of ``_JOB["result"]`` (None when it has no such figure)."""
    fig = _figure_makers(_JOB["result"])[stem]()
    return None if fig is None else figure_to_png(fig)


def _identification_makers(ident) -> dict:
    """File stem -> a function drawing that identification figure (from ``ident`` alone)."""
    from types import SimpleNamespace

    return {s: f for s, f in _figure_makers(SimpleNamespace(identification=ident, replays=()),
                                            twins=False).items() if s in _IDENTIFICATION_STEMS}


_IDENTIFICATION_STEMS = ("force", "speed", "bias", "stiffness", "damping", "mass", "output",
                         "contact_directions")


def _render_identification(stem: str) -> bytes | None:
    """PNG bytes of one identification figure of ``_JOB["ident"]`` (forked worker)."""
    fig = _identification_makers(_JOB["ident"])[stem]()
    return None if fig is None else figure_to_png(fig)


def _render_sent(stems: list[str], result) -> list:
    """PNG bytes of figures of a ``result`` sent to a worker (pickled)."""
    makers = _figure_makers(result)
    out = []
    for s in stems:
        fig = makers[s]()
        out.append(None if fig is None else figure_to_png(fig))
    return out


class FigureDrawing:
    """The report's PNG figures, drawn in worker processes from the identification on.

    :meth:`start` (``run_task``'s ``on_identified`` hook) forks the workers and
    has them draw the identification figures while the replays are computed;
    :func:`write_pipeline_report` (``drawing=``) draws the stiffness schedule
    and the errors in this process meanwhile, and sends the workers the
    finished result (pickled: they forked before it existed) for the PNG
    twins of the interactive figures, when those are asked for.
    Where the platform does not fork, or with one worker, :meth:`start` does
    nothing and the report draws as it would without it.  The PNG bytes are
    the same either way.

    Parameters
    ----------
    workers : int
        Worker processes.
    stems : sequence of str, optional
        The identification figures that :meth:`start` draws (default: all of
        them; the others are drawn with the rest of the report's figures).
    """

    def __init__(self, workers: int = D.FIGURE_WORKERS,
                 stems: tuple[str, ...] | None = None) -> None:
        self.workers = workers
        self.stems = _IDENTIFICATION_STEMS if stems is None else tuple(stems)
        self._pool: Any = None
        self._futures: dict = {}

    def start(self, ident, plan=None) -> None:
        """Fork the workers and start drawing the identification figures of ``ident``.

        Parameters
        ----------
        ident : Identification
        plan : ReplayPlan, optional
            Unused (the hook's signature).
        """
        import multiprocessing as mp

        if self._pool is not None or self.workers <= 1 or \
                "fork" not in mp.get_all_start_methods():
            return
        from concurrent.futures import ProcessPoolExecutor

        # imported before the fork (while this process alone computes), not in each worker
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401

        _JOB["ident"] = ident
        try:
            # the workers fork at the first submit, from this thread, and inherit ident
            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("fork"))
            for stem in _identification_makers(ident):
                if stem in self.stems:
                    self._futures[stem] = self._pool.submit(_render_identification, stem)
        except BaseException:
            self.close()
            raise
        finally:
            _JOB.clear()

    def figures(self, result, twins: bool):
        """``(stems, collect)`` for the report (see :func:`_start_figures`)."""
        if self._pool is None:
            return _start_figures(result, self.workers, twins)
        stems = list(_figure_makers(result, twins))
        rest = [s for s in stems if s not in self._futures]
        # the two result figures are drawn here (collect) while the workers finish; the
        # interactive figures' twins, when asked for, go to the workers (result pickled)
        here = [s for s in rest if not _is_twin(s)]
        away = [s for s in rest if _is_twin(s)]
        chunks = [away[i::self.workers] for i in range(self.workers) if away[i::self.workers]]
        try:
            sent = [(c, self._pool.submit(_render_sent, c, result)) for c in chunks]
        except BaseException:
            self.close()
            raise

        def collect() -> list:
            try:
                got = dict(zip(here, _render_sent(here, result), strict=True))
                got.update({s: f.result() for s, f in self._futures.items()})
                for c, f in sent:
                    got.update(zip(c, f.result(), strict=True))
                return [got[s] for s in stems]
            finally:
                self.close()

        return stems, collect

    def close(self) -> None:
        """Stop the workers (nothing if none was started); pending figures are dropped."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        self._pool = None
        self._futures = {}


def _start_figures(result, workers: int, twins: bool = True):
    """Start drawing the report's PNGs; returns ``(stems, collect)``.

    With ``workers > 1`` (where the platform forks) the figures are drawn in
    worker processes forked now, from this thread, which inherit ``result``;
    ``collect()`` waits for their PNG bytes.  Otherwise ``collect()`` draws them.
    """
    import multiprocessing as mp

    stems = list(_figure_makers(result, twins))
    if workers <= 1 or "fork" not in mp.get_all_start_methods():
        def draw_here() -> list:
            _JOB["result"] = result
            try:
                return [_render(s) for s in stems]
            finally:
                _JOB.clear()

        return stems, draw_here

    from concurrent.futures import ProcessPoolExecutor

    # imported before the fork, so the workers need not import them each
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401

    _JOB["result"] = result
    pool = ProcessPoolExecutor(min(workers, len(stems)), mp_context=mp.get_context("fork"))
    try:
        futures = [pool.submit(_render, s) for s in stems]
    except BaseException:
        pool.shutdown(cancel_futures=True)
        _JOB.clear()
        raise

    def collect() -> list:
        try:
            return [f.result() for f in futures]
        finally:
            pool.shutdown(cancel_futures=True)
            _JOB.clear()

    return stems, collect


def render_figures(result: TaskResult, workers: int = D.FIGURE_WORKERS) -> dict:
    """Every PNG figure of the report as bytes, by file stem, in the report's order.

    Parameters
    ----------
    result : TaskResult
    workers : int
        Processes drawing the figures: 1 draws them here; more fork workers
        (where the platform forks; otherwise they are drawn here).  The bytes
        are the same either way.

    Returns
    -------
    dict of str to bytes
        Figures absent from this result (no contact: no ``contact_directions``)
        are left out.
    """
    stems, collect = _start_figures(result, workers)
    return {s: b for s, b in zip(stems, collect(), strict=True) if b is not None}


def write_pipeline_report(result: TaskResult, summary: dict, out_dir: str | os.PathLike,
                          interactive: bool = True, workers: int = D.FIGURE_WORKERS,
                          static_figures: bool | None = None,
                          while_drawing: Callable[[], None] | None = None,
                          drawing: FigureDrawing | None = None) -> Path:
    """Write every figure into ``out_dir/figures`` and ``out_dir/report.html``.

    Parameters
    ----------
    result : TaskResult
    summary : dict
        :func:`impedance_pbd.pipeline.summarize` of ``result``.
    out_dir : path
    interactive : bool
        Add the interactive (plotly) time series; plotly.js is inlined, so the
        page stays self-contained and works offline.
    workers : int
        Processes drawing the PNG figures (:func:`render_figures`); the
        interactive figures are built here meanwhile.
    static_figures : bool, optional
        Also draw the PNG versions of the figures the report shows
        interactively (the demonstration and each replay: 6 of the 16 PNGs,
        about a third of the drawing time).  Default: only when
        ``interactive`` is False (the report then shows the PNGs instead).
    while_drawing : callable, optional
        Called here once the PNG workers have started (other output the
        caller writes meanwhile: the plan and the log, say); the workers are
        waited for even when it raises.
    drawing : FigureDrawing, optional
        Workers started on the identification (:meth:`FigureDrawing.start`):
        they draw the figures instead of ``workers`` new ones, and are closed.

    Returns
    -------
    Path
        ``out_dir/report.html``.
    """
    out = Path(out_dir)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    # the PNGs are drawn in worker processes while this one builds the plotly figures
    if static_figures is None:
        static_figures = not interactive
    if drawing is not None:
        stems, collect = drawing.figures(result, twins=static_figures)
    else:
        stems, collect = _start_figures(result, workers, twins=static_figures)
    try:
        if while_drawing is not None:
            while_drawing()
        plots = {}
        if interactive:
            plots["demonstration"] = demonstration_spec(result)
            plots["identification"] = identification_spec(result)
            for o in result.replays:
                plots[o.perturbation.name] = replay_spec(result, o)
    finally:
        pngs = {s: b for s, b in zip(stems, collect(), strict=True) if b is not None}

    figs = _ReportFigures(figdir, pngs, plots)
    rep = HtmlReport(f"impedance-pbd demo: {result.task.name}")
    _summary_section(rep, result, summary, interactive)
    _demonstration_section(rep, figs)
    _identification_section(rep, summary, figs)
    _plan_and_replay_sections(rep, result, summary, figs)
    _thesis_section(rep, summary)
    path = rep.write(out / "report.html")
    _log.debug("wrote report.html (%.1f MB)", path.stat().st_size / 1e6)
    return path


@dataclass
class _ReportFigures:
    """The drawn PNGs (by stem, written to ``figdir`` when added) and plotly figures."""

    figdir: Path
    pngs: dict
    plots: dict

    def png(self, rep: HtmlReport, stem: str, caption: str) -> None:
        """Write ``figures/<stem>.png`` and add it to ``rep``; nothing if it was not drawn."""
        from impedance_pbd._io import atomic_write_bytes

        if stem not in self.pngs:
            return
        atomic_write_bytes(self.figdir / f"{stem}.png", self.pngs[stem])
        _log.debug("wrote figures/%s.png", stem)
        rep.figure(self.pngs[stem], caption, f"{stem}.png")

    def interactive(self, rep: HtmlReport, key: str, caption: str) -> None:
        """Add the plotly figure ``key`` to ``rep`` (nothing without interactive figures)."""
        if key in self.plots:
            rep.interactive(self.plots[key], caption)


def _main_contact(summary: dict) -> dict:
    cs = summary["identification"]["contact_segments"]
    return max(cs, key=lambda s: s["end"] - s["start"]) if cs else {}


def _c8(summary: dict) -> tuple[str | None, dict]:
    name = _c8_replay(summary)
    return name, (summary["replays"].get(name, {}) if name else {})


def _summary_section(rep: HtmlReport, result, summary: dict, interactive: bool) -> None:
    task = result.task
    rep.section("Summary")
    rep.paragraph(task.task.description or task.name)
    nominal = summary["replays"].get("nominal", {})
    c8_name, c8 = _c8(summary)
    main = _main_contact(summary)
    demo = summary.get("demonstration", {})
    rows = [
        ["contact gained / lost (true)", _fmt(demo.get("contact_gained")),
         _fmt(demo.get("contact_lost")), "s"],
        ["constrained phase (identified)", _fmt(main.get("start")), _fmt(main.get("end")), "s"],
        ["normal error / surface error", _fmt(main.get("normal_error_deg")),
         _fmt(main.get("surface_distance_error"), 1e3), "deg / mm"],
        ["apparent stiffness (identified / expected)", _fmt(main.get("apparent_stiffness")),
         _fmt(summary["true_surface"].get("apparent_stiffness_expected")), "N/m"],
        ["impact peak / duration (nominal replay)", _fmt(nominal.get("impact", {}).get("peak")),
         _fmt(nominal.get("impact", {}).get("duration")), "N / s"],
        [f"impact peak / duration ({c8_name} replay)", _fmt(c8.get("impact", {}).get("peak")),
         _fmt(c8.get("impact", {}).get("duration")), "N / s"],
        ["thesis C8 impact peak / duration (object about 2 cm lower)", "31", "0.02", "N / s"],
    ]
    rep.table(rows, ["quantity", "value", "value", "unit"])
    if result.warnings:
        rep.paragraph("Warnings: " + "; ".join(result.warnings))
    if interactive:
        rep.paragraph("Interactive figures: drag to zoom (double-click to reset), hover for "
                      "values, click a legend entry to hide or show its traces.")


def _demonstration_section(rep: HtmlReport, figs: _ReportFigures) -> None:
    rep.section("Demonstration")
    rep.paragraph("The arm runs in zero-gravity mode while a virtual hand (a spring-damper "
                  "on the controlled axes) guides it through approach, pressing and wiping, "
                  "and retreat. The log holds what the sensors measure: Lambda(theta) from "
                  "quantised encoders and the F/T force with noise.")
    figs.interactive(rep, "demonstration",
                     "Demonstrated positions and normal force (interactive).")
    figs.png(rep, "demonstration", "Demonstrated positions and force.")


_IDENTIFICATION_CAPTIONS = {
    "force": "Measured force (thesis Fig. 5.2 style).",
    "speed": "Speed of the VSF position and the low-speed bound X_H/T_H (Fig. 5.4).",
    "bias": "Bias c: recursive (lines), batch (dash-dot), uncertainty (gray) (Fig. 5.5).",
    "stiffness": "Stiffness K (Fig. 5.6).",
    "damping": "Damping B (Fig. 5.7).",
    "mass": "Mass M (Fig. F.1).",
    "output": "Measured vs model output (Fig. 5.8).",
    "contact_directions": "Contact directions by SVD (Figs. F.25-F.27).",
}


def _identification_section(rep: HtmlReport, summary: dict, figs: _ReportFigures) -> None:
    rep.section("Identification")
    cs = summary["identification"]["contact_segments"]
    seg_rows = [[s["start"], s["end"], _fmt(s.get("apparent_stiffness")),
                 _fmt(s.get("apparent_stiffness_uncertainty")),
                 _fmt(s.get("environment_stiffness")),
                 _fmt(s.get("normal_error_deg")), _fmt(s.get("surface_distance_error"), 1e3)]
                for s in cs]
    rep.table(seg_rows, ["start [s]", "end [s]", "k_app [N/m]", "+- [N/m]", "k_E [N/m]",
                         "normal err [deg]", "surface err [mm]"])
    figs.interactive(rep, "identification",
                     "Recursive stiffness estimates with their uncertainty bands, batch "
                     "estimates and discontinuities (interactive).")
    for stem, caption in _IDENTIFICATION_CAPTIONS.items():
        figs.png(rep, stem, caption)


def _plan_and_replay_sections(rep: HtmlReport, result, summary: dict,
                              figs: _ReportFigures) -> None:
    rep.section("Plan")
    rep.paragraph("Constrained phases get K_x = k_f n n^T + k_p (I - n n^T) (F.3) and the "
                  "setpoint x_demo + n n^T F_demo / k_f (F.4), faded in at touch-down; free "
                  "phases keep the demonstrated path with the free-motion gains. Positions "
                  "are smoothed (2nd-order 20 Hz), forces (1st-order 5 Hz), both zero-phase, "
                  "then downsampled by 10 (plan.csv).")
    figs.png(rep, "stiffness_schedule", "Stiffness schedule and gain blend.")

    rep.section("Replays")
    ev_rows = []
    for name, ev in summary["replays"].items():
        ev_rows.append([name, _fmt(ev["position_error"]["max"], 1e3),
                        _fmt(ev["position_error"]["rms"], 1e3),
                        _fmt(ev["force_error"]["max"]), _fmt(ev["force_error"]["rms"]),
                        _fmt(ev["force_error"]["steady"]), _fmt(ev["mean_force_replay"]),
                        _fmt(ev.get("predicted_force")), _fmt(ev["impact"]["peak"]),
                        _fmt(ev["impact"]["duration"]), ev["contact_losses"]])
    rep.table(ev_rows, ["surface", "pos max [mm]", "pos rms [mm]", "force max [N]",
                        "force rms [N]", "force steady [N]", "mean force [N]",
                        "predicted (6.7) [N]", "impact [N]", "impact width [s]",
                        "contact losses"])
    figs.png(rep, "errors", "Tangential position and normal force errors.")
    for o in result.replays:
        name = o.perturbation.name
        figs.interactive(rep, name, f"Replay on the {name} surface (interactive).")
        figs.png(rep, f"replay_{name}", f"Replay on the {name} surface.")


def _thesis_section(rep: HtmlReport, summary: dict) -> None:
    rep.section("Simulation and the thesis's experiment")
    rep.paragraph(
        "The thesis replayed this task on the real arm (C8): contact at 12.4 s with a z-force "
        "peak of about 31 N for about 0.02 s, no continuous bouncing, reasonable position "
        "tracking and poor force tracking, because the object stood about 2 cm lower than "
        "in the demonstration and the demonstrated force was noisy. The 'lowered' replay "
        "reproduces the first cause: the force drops by about k_E k_f/(k_E + k_f) times the "
        "offset, as (6.7)/(6.8) predict, so the C8 row below compares it. The simulation has "
        "no motor friction, no transmission play and exact gravity compensation, and its "
        "encoder and force noise are models, so its errors are smaller than the experiment's "
        "(C5, C6: nominal surface); the impact peak depends on the setpoint fade-in (0 gives "
        "the thesis's literal design).")
    nominal = summary["replays"].get("nominal", {})
    c8_name, c8 = _c8(summary)

    def errors(ev: dict, which: str) -> str:
        return (f"{_fmt(ev.get('position_error', {}).get(which), 1e3)} mm / "
                f"{_fmt(ev.get('force_error', {}).get(which))} N")

    rows = [["C5 max x error / max force error", "3.1 mm / 3.89 N", "nominal",
             errors(nominal, "max")],
            ["C6 steady x error / force error", "1.76 mm / 1.76 N", "nominal",
             errors(nominal, "steady")],
            ["C8 impact peak / duration", "31 N / 0.02 s", c8_name or "n/a",
             f"{_fmt(c8.get('impact', {}).get('peak'))} N / "
             f"{_fmt(c8.get('impact', {}).get('duration'))} s"]]
    rep.table(rows, ["figure", "thesis (experiment)", "replay surface", "this simulation"])
