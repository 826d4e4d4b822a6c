"""``impedance-pbd topics SOURCE``: what a bag (or an HDF5 file) holds.

For a ROS 1 / ROS 2 bag or an MCAP file: one line per topic with its message
type, count, rate (from the receive times) and the frames it names (TF frame
pairs, the ``frame_id`` of stamped messages).  For an HDF5 file: the
demonstration groups and their datasets with shapes.
"""

from __future__ import annotations

import argparse
import logging

from impedance_pbd.cli._output import add_output_options, configure

__all__ = ["register"]

_log = logging.getLogger("impedance_pbd.cli")


def register(subparsers) -> None:
    """Add the ``topics`` command."""
    p = subparsers.add_parser(
        "topics", help="list the topics of a ROS bag / MCAP file (or an HDF5 file's datasets)",
        description="List what a recording holds, to choose --pose-topic, --wrench-topic, "
                    "--frames, --demo and --columns for convert, identify, plan and replay.")
    p.add_argument("source", metavar="SOURCE", help=".bag, .mcap, ROS 2 bag directory or .h5")
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from impedance_pbd.errors import InputError
    from impedance_pbd.logs import list_demos, list_topics, source_kind

    configure(args)
    kind = source_kind(args.source)
    if kind == "hdf5":
        for group, dsets in list_demos(args.source):
            _log.info(group)
            for rel, shape in dsets:
                _log.info(f"  {rel:40s} {shape}")
        return 0
    if kind != "bag":
        raise InputError(f"{args.source}: not a ROS bag, MCAP or HDF5 file (expected .bag, "
                         f".mcap, a ROS 2 bag directory or .h5); CSV/Parquet logs have columns, "
                         f"not topics")
    infos = list_topics(args.source)
    _log.info(f"{'topic':32s} {'type':40s} {'messages':>9s} {'rate':>12s}")
    for ti in infos:
        _log.info(ti.line())
    return 0
