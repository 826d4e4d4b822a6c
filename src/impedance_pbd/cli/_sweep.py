"""``impedance-pbd sweep``: how robust is a taught plan?  Replays over a sweep of surfaces.

Writes ``DIR/sweep.parquet`` (one row per replay), ``DIR/sweep.json`` (the
region where the task holds, the "what to change" line), heat maps in
``DIR/figures/`` and ``DIR/sweep.html``.  Finished points are appended to
``DIR.sweep-checkpoint.jsonl`` beside ``DIR`` while the sweep runs, so
``--resume`` continues an interrupted sweep; the checkpoint is removed when the
outputs are written.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from impedance_pbd import defaults as D
from impedance_pbd.cli._args import count, non_negative, positive_int
from impedance_pbd.cli._output import add_output_options, configure

__all__ = ["register", "run"]

_log = logging.getLogger("impedance_pbd.cli")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="replay a plan over a grid of perturbed surfaces, gains and seeds",
        description="Replay a plan (plan.json, a directory with one, or a demonstration log "
                    "whose plan is designed with the scenario's settings) on a grid or a "
                    "Latin-hypercube sample of surface perturbations, gains and "
                    "demonstration seeds; write sweep.parquet, sweep.json (where the task "
                    "holds), heat maps and sweep.html.")
    p.add_argument("source", metavar="PLAN_OR_LOG",
                   help="plan.json (or its directory) or a CSV/CSV.gz/Parquet log")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE",
                   help="task scenario: arm, surface, plant, replay settings")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--grid", action="append", metavar="SPEC",
                   help="surface variables NAME=START:STOP:N[:log] or NAME=VALUE, comma "
                        "separated: offset (m, along the outward normal), stiffness (N/m) or "
                        "stiffness_scale, tilt (deg), friction; e.g. "
                        "offset=-0.03:0.01:9,stiffness=1e3:1e6:7:log,tilt=0:10:6")
    p.add_argument("--lhs", type=positive_int, default=None, metavar="N",
                   help="a Latin-hypercube sample of N surfaces over the --grid ranges "
                        "instead of the full grid")
    p.add_argument("--lhs-seed", type=count, default=0, metavar="SEED",
                   help="seed of the Latin-hypercube sample (default 0)")
    p.add_argument("--seeds", type=count, default=0, metavar="N",
                   help="also sweep N simulated demonstrations of the scenario (hand-path "
                        "seeds seed+1..seed+N; default 0: the input only)")
    p.add_argument("--gains", action="append", metavar="SPEC",
                   help="gains to sweep, as --grid: k_f, k_p (N/m), damping (constrained, "
                        "along the normal) and damping_tangent (N s/m), f_high, f_low (N); "
                        "the scenario's value is always included.  k_f, k_p and damping "
                        "need a log")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="worker processes (default: every core; 1 = in this process)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT|local",
                   help="run on a Dask cluster: a running scheduler's address, or 'local' "
                        "for a Dask LocalCluster of --workers processes")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted sweep from its checkpoint")
    p.add_argument("--max-force-error", type=non_negative, default=D.MAX_FORCE_ERROR,
                   metavar="FRACTION",
                   help="criterion: steady force error / demonstrated force (default %(default)g)")
    p.add_argument("--max-impact", type=non_negative, default=D.MAX_IMPACT, metavar="N",
                   help="criterion: impact peak, N (default %(default)g)")
    p.add_argument("--max-contact-losses", type=count, default=D.MAX_CONTACT_LOSSES,
                   metavar="K",
                   help="criterion: contact losses in the constrained phase (default %(default)d)")
    p.add_argument("--max-position-error", type=non_negative,
                   default=D.MAX_POSITION_ERROR, metavar="M",
                   help="criterion: steady tangential position error, m (default %(default)g)")
    p.add_argument("--no-figures", action="store_true", help="no PNG figures or HTML page")
    add_output_options(p)
    p.set_defaults(func=run)


def checkpoint_path(out: str | Path) -> Path:
    """Where a sweep into ``out`` keeps its finished points while it runs."""
    o = Path(out)
    return o.parent / f"{o.name}.sweep-checkpoint.jsonl"


def run(args: argparse.Namespace) -> int:
    import time

    from impedance_pbd._io import check_out_dir, staged_dir, write_json
    from impedance_pbd.errors import InputError
    from impedance_pbd.pipeline import builtin_tasks, load_task
    from impedance_pbd.pipeline._sweep import (
        GAIN_VARIABLES,
        PERTURBATION_VARIABLES,
        Criteria,
        SweepSpec,
        parse_axes,
        read_source,
        run_sweep,
        summarize_sweep,
        write_parquet,
    )

    check_out_dir(args.out, [args.source, args.scenario])
    configure(args)
    grid = tuple(parse_axes(args.grid, "--grid", PERTURBATION_VARIABLES))
    gains = tuple(parse_axes(args.gains, "--gains", GAIN_VARIABLES))
    if not grid and not gains and not args.seeds:
        raise InputError("sweep: nothing to sweep; give --grid, --gains or --seeds")
    task = load_task(args.scenario)
    if args.scenario in builtin_tasks():
        from impedance_pbd.pipeline import builtin_task_text

        text = builtin_task_text(args.scenario)
    else:
        text = Path(args.scenario).read_text(encoding="utf-8")
    kind, source = read_source(args.source)
    spec = SweepSpec(grid=grid, gains=gains, lhs=args.lhs, lhs_seed=args.lhs_seed,
                     seeds=args.seeds)
    crit = Criteria(args.max_force_error, args.max_impact, args.max_contact_losses,
                    args.max_position_error)
    ck = checkpoint_path(args.out)
    if ck.exists() and not args.resume:
        _log.info(f"note: starting afresh over the checkpoint {ck} (--resume continues it)")
    t0 = time.perf_counter()
    last = [0.0]

    def progress(done: int, total: int) -> None:
        now = time.perf_counter()
        if now - last[0] > 2.0 or done == total:
            last[0] = now
            _log.info(f"  {done}/{total} points ({now - t0:.0f} s)")

    result = run_sweep(task, kind, source, spec, workers=args.workers,
                       scheduler=args.scheduler, checkpoint=ck, resume=args.resume,
                       source_name=str(args.source), task_text=text, progress=progress)
    summary = summarize_sweep(result, crit)
    out = Path(args.out)
    with staged_dir(out, [args.source, args.scenario]) as stage:
        write_parquet(result, crit, stage / "sweep.parquet")
        write_json(stage / "sweep.json", summary)
        if not args.no_figures:
            from impedance_pbd.report._sweep_html import write_sweep_report

            write_sweep_report(result, summary, crit, stage)
    ck.unlink(missing_ok=True)
    n = summary["points"]
    _log.info(f"{n} points ({result.computed} computed, {n - result.computed} from the checkpoint) "
             f"in {result.seconds:.1f} s on {result.workers} worker(s); "
             f"{summary['failed_points']} failed")
    _log.info(f"the task holds on {summary['region']['holds_fraction'] * 100:.0f} % of the swept "
             f"surfaces at the nominal gains ({crit.describe()})")
    if summary["what_to_change"]:
        _log.info(f"what to change: {summary['what_to_change']}")
    _log.info(f"wrote {out / 'sweep.parquet'}, sweep.json"
             + ("" if args.no_figures else ", figures/ and sweep.html"))
    return 0
