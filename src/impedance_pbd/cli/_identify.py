"""``impedance-pbd identify LOG --out DIR``: impedance perception of a demonstration log.

Writes ``DIR/identification.json`` (parameters, discontinuities, segments with
batch estimates, normal, surface point, stiffness along the normal and the
designed ``K_x``), ``DIR/recursive.csv`` (per-sample recursive estimates and
uncertainties, optionally decimated) and the thesis's figures as PNG.  Every
output is staged and moved into ``DIR`` only when all of it has been written;
on bad input nothing is written and the exit status is 2.

Defaults are the thesis's experiments (Chapter 6, :mod:`impedance_pbd.defaults`):
A = 0.5, U = 0.1, K_v = 700 N/m, B_v = 10 N s/m, X_H = 0.02 m, T_H = 1 s,
force-threshold detection at 0.5 N (App. F.3), k_f = 200 N/m, k_p = 2000 N/m, a
50 Hz zero-phase prefilter; the identified axes are those the data span.
``--scenario`` applies a task's settings instead (the identification of
``plan`` and ``replay``).
"""

from __future__ import annotations

import argparse
import logging
from typing import Any

from impedance_pbd import defaults as D
from impedance_pbd.cli._args import non_negative, positive, positive_int
from impedance_pbd.cli._output import add_output_options, configure
from impedance_pbd.cli._source import add_source_options

__all__ = ["register", "run"]

_log = logging.getLogger("impedance_pbd.cli")

_OPTION_OF_FIELD = {
    "axes": "--axes", "K_v": "--kv", "B_v": "--bv", "X_H": "--xh", "T_H": "--th", "A": "--a",
    "U": "--u", "detector": "--detector", "force_threshold": "--force-threshold",
    "noise_floor": "--noise-floor", "damping": "--damping", "reset_margin": "--reset-margin",
    "max_kappa_window": "--kappa-window", "residual_floor_relative": "--relative-floor",
}


def _axes(text: str) -> str:
    from impedance_pbd.errors import InputError
    from impedance_pbd.perception import parse_axes

    try:
        parse_axes(text, "--axes")
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def register(subparsers) -> None:
    """Add the ``identify`` command."""
    p = subparsers.add_parser(
        "identify",
        help="identify contact impedance, discontinuities and contact normal from a log",
        description=(
            "Impedance perception (thesis Section 3.3) of a demonstration log with columns "
            "t,x,y,z,fx,fy,fz (CSV, CSV.gz or Parquet; force applied to the environment). "
            "Defaults are the thesis's experiments."
        ),
    )
    p.add_argument("log", metavar="SOURCE", nargs="+",
                   help="demonstration log (.csv, .csv.gz, .parquet) or recording (.bag, "
                        ".mcap, ROS 2 bag directory, .h5; see the source options)")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.add_argument("--scenario", metavar="NAME|FILE", default=None,
                   help="apply a task's [identification] and [design] settings (prefilter, "
                        "detector, thresholds, finger, k_f, k_p): the same identification as "
                        "'plan' and 'replay' with that task; the estimator options below are "
                        "then ignored")
    p.add_argument("--axes", type=_axes, default=None,
                   help="identified components, e.g. xz or xyz (default: the axes the data "
                        "span, i.e. along which the tip moved > 1 mm or pushed more than the "
                        "force threshold)")
    p.add_argument("--prefilter-hz", type=non_negative,
                   default=D.PREFILTER_HZ, metavar="HZ",
                   help="zero-phase 4th-order low-pass of position and force before "
                        "identification, Hz (0 = none; default %(default)g)")
    p.add_argument("--detector", choices=("model", "threshold"), default="threshold",
                   help="discontinuity detector: force threshold (default) or model mismatch")
    p.add_argument("--force-threshold", type=positive,
                   default=D.FORCE_THRESHOLD, metavar="N",
                   help="contact threshold on the force norm, N (default %(default)g)")
    p.add_argument("--noise-floor", type=non_negative, default=None,
                   metavar="N", help="no-contact force level, N (default: estimated, at least "
                                     f"{D.NOISE_FLOOR_FRACTION:g} x the threshold)")
    p.add_argument("--kv", type=positive, default=D.K_V,
                   help="VSF stiffness K_v, N/m (default %(default)g)")
    p.add_argument("--bv", type=positive, default=D.B_V,
                   help="VSF damping B_v, N s/m (default %(default)g)")
    p.add_argument("--xh", type=positive, default=D.X_H,
                   help="half-life of forgetting in space X_H, m (default %(default)g)")
    p.add_argument("--th", type=positive, default=D.T_H,
                   help="half-life of forgetting in time T_H, s (default %(default)g)")
    p.add_argument("--a", type=positive, default=D.A_EXPERIMENT,
                   help="confidence-ellipsoid size A (0.5 experiments, 0.1 simulation; "
                        "default %(default)g)")
    p.add_argument("--u", type=positive, default=D.U,
                   help="look-back distance U of the model-mismatch test (default %(default)g)")
    p.add_argument("--kf", type=positive, default=D.K_F,
                   help="controller stiffness along the normal k_f, N/m (default %(default)g)")
    p.add_argument("--kp", type=positive, default=D.K_P,
                   help="controller stiffness across the normal k_p, N/m (default %(default)g)")
    p.add_argument("--damping", type=non_negative, default=0.0,
                   help="Levenberg-Marquardt damping of the least-squares solve (default 0)")
    p.add_argument("--reset-margin", type=non_negative, default=D.RESET_MARGIN,
                   help="post-reset margin of the model-mismatch test (forgetting scale; "
                        "default %(default)g)")
    p.add_argument("--relative-floor", type=non_negative, default=0.0,
                   help="floor on the residual matrix S relative to the force power "
                        "(1e-9 for noise-free simulated data; default 0)")
    p.add_argument("--kappa-window", type=positive, default=D.MAX_KAPPA_WINDOW,
                   metavar="S", help="longest stored look-back for kappa, s (default %(default)g)")
    p.add_argument("--decimate", type=positive_int, default=1, metavar="N",
                   help="write every N-th sample to recursive.csv (default 1)")
    p.add_argument("--friction", action="store_true",
                   help="also fit Coulomb + viscous friction along the surface (mu, b_t with "
                        "95 %% intervals) and the normal impedance with it removed, per contact "
                        "segment, into identification.json (beyond the thesis; off by default)")
    p.add_argument("--contact-models", action="store_true",
                   help="also fit Kelvin-Voigt and Hunt-Crossley (f_n = k d^n + lam d^n d') along "
                        "the normal by nonlinear least squares, with a BIC choice, per contact "
                        "segment, into identification.json (beyond the thesis; off by default)")
    p.add_argument("--velocity", choices=("tustin", "kalman"), default="tustin",
                   help="also fit every contact on Kalman-smoothed velocity and acceleration "
                        "(constant-jerk model, noise from the data) into identification.json "
                        "(kalman; beyond the thesis) -- the thesis's Tustin differences stay the "
                        "result (default %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    add_source_options(p)
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="several logs or a directory of logs (a fleet): worker processes "
                        "(default: every core); one folder DIR/<log>/ each and DIR/fleet.csv")
    add_output_options(p)
    p.set_defaults(func=run)


def _estimator_params(args: argparse.Namespace, axes: tuple[int, ...], ts: float) -> Any:
    """The estimator settings from the options (:data:`_OPTION_OF_FIELD`) at ``ts`` (s);
    a bad value is named by its option."""
    from impedance_pbd.errors import InputError
    from impedance_pbd.perception import EstimatorParams

    values = {field: getattr(args, option.lstrip("-").replace("-", "_"))
              for field, option in _OPTION_OF_FIELD.items()}
    values.update(axes=axes, sample_time=ts, max_kappa_window=max(args.kappa_window, 2 * ts))
    try:
        return EstimatorParams(**values)
    except InputError as exc:  # name the command-line option, not the dataclass field
        msg = str(exc)
        for field, option in _OPTION_OF_FIELD.items():
            msg = msg.replace(f"EstimatorParams.{field}:", f"{option}:")
        raise InputError(msg) from None


def _identification(args: argparse.Namespace, log: Any, task: Any, say) -> Any:
    """Identify ``log`` with the task's settings (``--scenario``) or the options'."""
    from impedance_pbd.perception import data_axes, identify, parse_axes
    from impedance_pbd.pipeline._run import prefilter

    axes = parse_axes(args.axes, "--axes") if args.axes is not None else None
    if task is not None:
        from impedance_pbd.pipeline import identify_log

        if axes is None:
            axes = parse_axes("".join(task.task.axes), "--scenario axes")
        say(f"identifying axes {''.join('xyz'[a] for a in axes)} with the settings of task "
            f"{task.name} ...")
        if args.friction or args.contact_models or args.velocity != "tustin":
            # identify_log's settings, with the extras
            from impedance_pbd.pipeline._run import estimator_params

            ident = identify(prefilter(log, task.identification.prefilter_hz),
                             estimator_params(task, log.sample_time, axes), k_f=task.design.k_f,
                             k_p=task.design.k_p, friction=args.friction,
                             contact_models=args.contact_models, velocity=args.velocity)
        else:
            ident = identify_log(task, log, axes)
        if args.decimate != 1:
            say("note: --decimate is ignored with --scenario")
        return ident
    if axes is None:
        axes = data_axes(log.position, log.force, args.force_threshold)
        say(f"axes from the data: {''.join('xyz'[a] for a in axes)} (--axes to choose)")
    params = _estimator_params(args, axes, log.sample_time)
    say(f"identifying axes {params.axis_names} with the {params.detector} detector ...")
    return identify(prefilter(log, args.prefilter_hz), params, k_f=args.kf, k_p=args.kp,
                    decimation=args.decimate, friction=args.friction,
                    contact_models=args.contact_models, velocity=args.velocity)


def _summary(ident: Any, say) -> None:
    """The identification's warnings and one line per contact (friction, contact model)."""
    for w in ident.warnings:
        _log.warning("%s", w)
    n_c = len(ident.contact_segments)
    say(f"found {len(ident.discontinuities)} discontinuities, {len(ident.segments)} segments "
        f"({n_c} in contact)")
    for s in ident.contact_segments:
        if s.apparent_stiffness is not None:
            assert s.normal is not None  # identify sets the normal with k_app
            say(f"  contact {s.start_time:.3f}-{s.end_time:.3f} s: k_app = "
                f"{s.apparent_stiffness:.4g} N/m, normal = "
                f"[{', '.join(f'{v:.3f}' for v in s.normal)}]")
        fr = (s.quality or {}).get("friction")
        if fr and fr.get("mu") is not None:
            say(f"    friction: mu = {fr['mu']:.4f} +- {1.96 * fr['mu_stderr']:.4f}, b_t = "
                f"{fr['b_t']:.3g} N s/m; without it k_app = {fr['apparent_stiffness']:.4g} N/m")
        cm = (s.quality or {}).get("contact_model")
        if cm and cm.get("preferred") is not None:
            hc = cm["hunt_crossley"]
            say(f"    contact model: {cm['preferred']} preferred (BIC difference "
                f"{cm['delta_bic']:.1f}); Hunt-Crossley k = {hc['k']:.4g} N/m^n, n = "
                f"{hc['exponent']:.3f} +- {1.96 * hc['exponent_stderr']:.3f}")


def run(args: argparse.Namespace) -> int:
    """Run the identification and write the outputs (atomically)."""
    from impedance_pbd.pipeline._fleet import fleet_dispatch

    if (rc := fleet_dispatch(args, run)) is not None:  # several logs: one folder each
        return rc
    from impedance_pbd._io import check_out_dir, staged_dir, write_json
    from impedance_pbd.cli._source import read_source, source_inputs
    from impedance_pbd.logs import write_table

    configure(args)

    def say(msg: str) -> None:
        _log.info(msg)

    inputs = [*source_inputs(args)] + ([args.scenario] if args.scenario else [])
    check_out_dir(args.out, inputs)  # SOURCE, --profile, a URDF --arm, the scenario
    task = None
    if args.scenario is not None:
        from impedance_pbd.pipeline import load_task

        task = load_task(args.scenario)
    log, _report = read_source(args)  # any source, the force sign and sensor options applied
    say(f"read {args.log}: {log.n_samples} samples, T_s = {log.sample_time * 1e3:.6g} ms, "
        f"{log.duration:.3f} s")
    ident = _identification(args, log, task, say)
    _summary(ident, say)
    with staged_dir(args.out, inputs) as stage:
        write_json(stage / "identification.json", ident.to_dict())
        write_table(ident.recursive.columns(), stage / "recursive.csv", missing_as_empty=True)
        n_fig = 0
        if not args.no_figures:
            from impedance_pbd.report._perception_figures import write_perception_figures

            n_fig = len(write_perception_figures(ident, stage))
    say(f"wrote {args.out}/identification.json, recursive.csv"
        + (f" and {n_fig} figures" if n_fig else ""))
    return 0
