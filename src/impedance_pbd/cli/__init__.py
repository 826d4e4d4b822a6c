"""The ``impedance-pbd`` command line.

Each command lives in its own module ``impedance_pbd.cli._<name>`` that exposes
``register(subparsers)`` and its handler ``run(args) -> int``, stored as ``func``
on the parsed namespace; helpers two commands share live in a shared module
(``_output``, ``_args``, ``_source``, ``_task_outputs``), never in another
command's.  Building the parser imports only the command modules, whose top
level and ``register`` import nothing beyond the standard library: numpy,
scipy, numba and the rest of the package are imported inside the handlers, so
``impedance-pbd --help`` and every ``COMMAND --help`` answer at once
(``tests/test_cli_help.py`` checks the import set).  Input errors
(:class:`impedance_pbd.InputError`) become one line on standard error and exit
status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from typing import NoReturn

from impedance_pbd.errors import InputError, InputWarning

__all__ = ["main", "build_parser"]

# Modules that register sub-commands, in the order shown by --help.
_COMMAND_MODULES = (
    "demo",
    "identify",
    "plan",
    "replay",
    "sweep",
    "reproduce",
    "simulate",
    "scenarios",
    "convert",
    "topics",
)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:  # pragma: no cover - exercised via CLI tests
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every registered command."""
    from impedance_pbd import __version__

    parser = _Parser(
        prog="impedance-pbd",
        description="Teach a robot contact tasks from one demonstration.",
    )
    parser.add_argument("--version", action="version", version=f"impedance-pbd {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in _COMMAND_MODULES:
        try:
            mod = importlib.import_module(f"impedance_pbd.cli._{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"impedance_pbd.cli._{name}":
                continue
            raise
        mod.register(sub)
    return parser


_SHOWWARNING = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Print an :class:`InputWarning` as one line on stderr; others as usual."""
    if isinstance(message, InputWarning) or (isinstance(category, type)
                                             and issubclass(category, InputWarning)):
        text = " ".join(str(message).split())
        print(f"impedance-pbd: warning: {text}", file=sys.stderr, flush=True)
        return
    _SHOWWARNING(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            # doubtful input (a likely unit mistake, a resampled log): one line on stderr
            warnings.simplefilter("always", InputWarning)
            warnings.showwarning = _show_warning
            rc = args.func(args)
    except InputError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        print(f"impedance-pbd: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("impedance-pbd: interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
