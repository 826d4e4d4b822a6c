"""Argument converters shared by the commands.

argparse names the option in its one-line error (``argument --kv: expected a
positive number, got '-1'``, exit status 2).  Standard library only, so that
building the parser stays fast (no numpy, scipy or numba for ``--help``).
"""

from __future__ import annotations

import argparse
import math

__all__ = ["positive", "non_negative", "positive_int", "count"]


def _check(text: str, parse, ok, what: str):
    try:
        v = parse(text)
    except ValueError:
        v = None
    if v is None or not ok(v):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return v


def positive(text: str) -> float:
    """A finite number > 0."""
    return _check(text, float, lambda v: math.isfinite(v) and v > 0, "a positive number")


def non_negative(text: str) -> float:
    """A finite number >= 0."""
    return _check(text, float, lambda v: math.isfinite(v) and v >= 0, "a non-negative number")


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return _check(text, int, lambda v: v >= 1, "a positive integer")


def count(text: str) -> int:
    """An integer >= 0."""
    return _check(text, int, lambda v: v >= 0, "an integer >= 0")
