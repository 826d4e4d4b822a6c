"""``impedance-pbd scenarios [show NAME]``: list or print the built-in scenarios."""

from __future__ import annotations

import argparse
import sys

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``scenarios`` command."""
    p = subparsers.add_parser("scenarios", help="list the built-in scenarios or print one",
                              description="Without arguments: list the built-in simulation "
                                          "and task scenarios. 'show NAME': print its TOML.")
    p.add_argument("action", nargs="?", choices=("list", "show"), default="list")
    p.add_argument("name", nargs="?", metavar="NAME", help="scenario to show")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """List or show."""
    from impedance_pbd.errors import InputError
    from impedance_pbd.pipeline import builtin_task_text, builtin_tasks, load_task
    from impedance_pbd.scenarios import builtin_names, builtin_text, load_scenario

    if args.action == "show":
        if not args.name:
            raise InputError("scenarios show: expected a scenario NAME; see 'impedance-pbd "
                             "scenarios'")
        if args.name in builtin_tasks():
            sys.stdout.write(builtin_task_text(args.name))
        else:
            sys.stdout.write(builtin_text(args.name))
        return 0
    if args.name:
        raise InputError(f"scenarios: unexpected argument {args.name!r} (did you mean "
                         f"'scenarios show {args.name}'?)")
    print("simulation scenarios (impedance-pbd simulate / reproduce):")
    for name in builtin_names():
        sc = load_scenario(name)
        print(f"  {name:26s} {sc.scenario.description}")
    print("task scenarios (impedance-pbd demo --scenario / plan / replay):")
    for name in builtin_tasks():
        print(f"  {name:26s} {load_task(name).task.description}")
    return 0
