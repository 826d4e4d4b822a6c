"""What the commands print: logging set-up, ``--quiet``/``--verbose``, progress bars.

The library logs through ``logging.getLogger("impedance_pbd")`` and never
prints.  A command calls :func:`configure` with its parsed arguments: one
handler on that logger writes INFO (and, with ``--verbose``, DEBUG) records to
standard output as plain lines, and warnings and errors to standard error as
``impedance-pbd: warning: ...``.  ``--quiet`` keeps only the warnings and
errors.  The progress bar (tqdm) goes to standard error, only on a terminal.
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import logging
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable

__all__ = ["add_output_options", "configure", "ensure_configured", "Stages", "iterate",
           "compile_notice"]

LOGGER = "impedance_pbd"

# Compiled kernels whose on-disk cache (numba ``cache=True``) a long run needs;
# an empty cache means a first run that compiles them.
_KERNEL_MODULES = ("impedance_pbd.simulation._kernel", "impedance_pbd.simulation._references",
                   "impedance_pbd.perception._kernel")
# On a cold cache a background process compiles what a run needs after the
# simulator while this one compiles the simulator (README, Performance / first
# run): module run as ``python -m MODULE CACHED...`` -> the cached modules it can fill
# (it is given those among them that are not cached yet)
_BACKGROUND = {"impedance_pbd.cli._warm": ("impedance_pbd.simulation._references",
                                           "impedance_pbd.perception._kernel")}
# ... and what this process compiles meanwhile: module -> its kernel, compiled by the
# module's ``SIGNATURE`` (the one specialisation a run uses)
_AHEAD = {"impedance_pbd.simulation._kernel": "simulate_kernel"}
# Wall time of that compilation on the reference 2-core machine, s: the simulator
# (18.1 s CPU) in this process beside the background job (17.3 s CPU: tracker, motor
# side, estimator), benchmarks/bench_compile.py (README, Performance / first run)
FIRST_RUN_COMPILE_S = 20


def add_output_options(parser: argparse.ArgumentParser) -> None:
    """Add ``-q/--quiet`` and ``-v/--verbose`` to a command's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    g = parser.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true",
                   help="print only warnings and errors (no progress, no summary lines)")
    g.add_argument("-v", "--verbose", action="store_true",
                   help="also print debugging details (files written, timings)")


class _Handler(logging.Handler):
    """Plain lines: INFO/DEBUG to stdout, WARNING+ to stderr; safe beside a tqdm bar."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            msg = self.format(record)
            if record.levelno >= logging.WARNING:
                stream = sys.stderr
                kind = "warning" if record.levelno < logging.ERROR else "error"
                msg = f"impedance-pbd: {kind}: {msg}"
            else:
                stream = sys.stdout
            if Stages.active:
                from tqdm import tqdm

                tqdm.write(msg, file=stream)
            else:
                stream.write(msg + "\n")
            stream.flush()
        except Exception:  # pragma: no cover - logging must never raise
            self.handleError(record)


def configure(args: argparse.Namespace | None = None) -> logging.Logger:
    """Attach the command-line handler to the ``impedance_pbd`` logger.

    Parameters
    ----------
    args : argparse.Namespace, optional
        Parsed arguments; ``quiet`` and ``verbose`` are read when present.

    Returns
    -------
    logging.Logger
        The ``impedance_pbd`` logger.
    """
    log = logging.getLogger(LOGGER)
    for h in [h for h in log.handlers if isinstance(h, _Handler)]:
        log.removeHandler(h)
    quiet = bool(getattr(args, "quiet", False))
    verbose = bool(getattr(args, "verbose", False))
    log.setLevel(logging.WARNING if quiet else logging.DEBUG if verbose else logging.INFO)
    h = _Handler()
    h.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(h)
    log.propagate = False
    return log


def ensure_configured() -> None:
    """:func:`configure` with the defaults unless a command already did."""
    if not any(isinstance(h, _Handler) for h in logging.getLogger(LOGGER).handlers):
        configure(None)


class Stages:
    """Stage lines (``[  1.2 s] message``) and a progress bar over a known number of stages.

    Each call of the instance logs one line and, from the second call on,
    advances the bar by one (the previous stage is done); :meth:`close` ends
    the bar.  Usable as the ``progress`` callback of :func:`run_task`.

    Parameters
    ----------
    total : int
        Number of stages (0: lines only, no bar).
    quiet : bool
        No bar.
    logger : logging.Logger, optional
        Defaults to ``impedance_pbd.cli``.
    """

    active = 0

    def __init__(self, total: int = 0, quiet: bool = False,
                 logger: logging.Logger | None = None) -> None:
        self.start = time.perf_counter()
        self.log = logger or logging.getLogger(f"{LOGGER}.cli")
        self._n = 0
        self._bar = None
        if total > 0 and not quiet:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit="stage", leave=False, file=sys.stderr,
                             disable=None, dynamic_ncols=True,
                             bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}]")
            if self._bar.disable:
                self._bar = None
            else:
                Stages.active += 1

    def __call__(self, msg: str) -> None:
        """Log a stage line; the previous stage is complete."""
        if self._bar is not None:
            if self._n:
                self._bar.update(1)
            self._bar.set_description_str(msg[:40], refresh=True)
        self._n += 1
        self.log.info("[%6.1f s] %s", time.perf_counter() - self.start, msg)

    def close(self) -> None:
        """Complete and remove the bar."""
        if self._bar is not None:
            self._bar.update(self._bar.total - self._bar.n)
            self._bar.close()
            self._bar = None
            Stages.active -= 1

    def __enter__(self) -> Stages:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def iterate(items: Iterable, desc: str, total: int | None = None,
            quiet: bool = False) -> Iterable:
    """Iterate with a progress bar on a terminal (tqdm), plainly otherwise.

    Parameters
    ----------
    items : iterable
    desc : str
        Label of the bar.
    total : int, optional
    quiet : bool
        No bar.
    """
    from tqdm import tqdm

    bar = tqdm(items, desc=desc, total=total, leave=False, file=sys.stderr,
               disable=True if quiet else None, dynamic_ncols=True)
    Stages.active += 1
    try:
        yield from bar
    finally:
        bar.close()
        Stages.active -= 1


def _uncached_kernels(modules: Iterable[str]) -> list[str]:
    """Names of the compiled entry kernels of ``modules`` with no on-disk cache yet."""
    try:
        from numba.core.caching import FunctionCache
        from numba.core.registry import CPUDispatcher
    except ImportError:  # pragma: no cover - numba is a dependency
        return []
    missing = []
    for name in modules:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        for attr, obj in vars(mod).items():
            if not (isinstance(obj, CPUDispatcher) and obj.__module__ == name):
                continue
            cache = getattr(obj, "_cache", None)
            if not isinstance(cache, FunctionCache):
                continue
            if obj.targetoptions.get("inline", "never") == "always":
                continue  # compiled into its callers, never cached on its own
            index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
            if index is not None and not os.path.exists(index):
                missing.append(f"{name}.{attr}")
    return missing


def _usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def _stop(proc: subprocess.Popen) -> None:
    """End the background compilation this process started, if it still runs."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:  # pragma: no cover - terminate ignored
            proc.kill()


def background_compile(missing: Iterable[str]) -> list[subprocess.Popen]:
    """Start one process per :data:`_BACKGROUND` module among the uncached ``missing``.

    Only with at least two usable CPUs (on one, the work would only interleave).
    Each child compiles into numba's file cache, which writes every entry
    atomically (data, then index); if this process needs a kernel before its
    child is done, it compiles the kernel itself, as without a child.  A child
    still running when this process exits is ended.

    Parameters
    ----------
    missing : iterable of str
        Uncached kernels as ``module.name`` (:func:`_uncached_kernels`).

    Returns
    -------
    list of subprocess.Popen
        The children started (empty when none).
    """
    if _usable_cpus() < 2:
        return []
    mods = {name.rsplit(".", 1)[0] for name in missing}
    procs = []
    for runner, cached in _BACKGROUND.items():
        todo = [m for m in cached if m in mods]
        if not todo:
            continue
        try:
            proc = subprocess.Popen([sys.executable, "-m", runner, *todo],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
        except OSError:  # no interpreter to start: this process compiles everything
            continue
        atexit.register(_stop, proc)
        procs.append(proc)
    return procs


def compile_notice(say: Callable[[str], None] | None = None,
                   modules: Iterable[str] = _KERNEL_MODULES, background: bool = True) -> bool:
    """One line when the compiled kernels are not cached yet (a first run).

    Parameters
    ----------
    say : callable, optional
        Receives the line; defaults to the ``impedance_pbd.cli`` logger (INFO).
    modules : iterable of str
        Modules whose entry kernels are checked.
    background : bool
        Also start the background compilation of the uncached kernels that
        :func:`background_compile` knows (the references' and the
        estimator's) and, if it started, compile the simulator in this
        process meanwhile (:func:`compile_ahead`), so that the two compile on
        two cores.

    Returns
    -------
    bool
        Whether the notice was given.
    """
    missing = _uncached_kernels(modules)
    if not missing:
        return False
    _notice(missing, say)
    if background and background_compile(missing):
        compile_ahead(missing)
    return True


def compile_ahead(missing: Iterable[str]) -> None:
    """Compile the uncached :data:`_AHEAD` kernels among ``missing`` in this process now.

    By their module's ``SIGNATURE``, so that a background process started by
    :func:`background_compile` meanwhile compiles what the run needs next.

    Parameters
    ----------
    missing : iterable of str
        Uncached kernels as ``module.name`` (:func:`_uncached_kernels`).
    """
    missing = set(missing)
    for name, kernel in _AHEAD.items():
        if f"{name}.{kernel}" in missing:
            mod = importlib.import_module(name)
            getattr(mod, kernel).compile(mod.SIGNATURE)


def _notice(missing: list[str], say: Callable[[str], None] | None) -> None:
    line = (f"first run: numba compiles the simulator and the estimator ({len(missing)} "
            f"kernel(s) not cached yet); expect about {FIRST_RUN_COMPILE_S} s more, once "
            f"(later runs load them from the cache)")
    (say or logging.getLogger(f"{LOGGER}.cli").info)(line)
