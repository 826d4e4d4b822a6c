"""A reusable validator: TOML tables -> frozen dataclasses, one-line errors.

Declare a frozen dataclass whose fields carry a :func:`spec` in their
metadata, then call :func:`parse_table`::

    @dataclass(frozen=True)
    class Wall:
        stiffness: float = field(default=5e4, metadata=spec("float", minimum=0.0,
                                                             unit="N/m"))
        normal: tuple = field(default=(0.0, 1.0, 0.0), metadata=spec("vector", length=3))

    wall = parse_table(Wall, toml_dict["wall"], "scene.toml", "wall")

Unknown keys, wrong types and out-of-range values raise
:class:`~impedance_pbd.InputError` with one line naming the file, the table
and the key, what was expected and what came.  Kinds:

``float``   a number (int accepted, bool rejected; ``inf`` only if ``allow_inf``)
``int``     an integer
``bool``    true / false
``str``     a string; ``choices`` restricts it
``vector``  a list of numbers (``length``; a bare number if ``scalar_ok``)
``matrix``  a number, a list (diagonal) or a list of lists (``size`` x ``size``)
``strings`` a list of strings (``choices`` applies to each)
``table``   a sub-table parsed into ``sub`` (another such dataclass)
``tables``  an array of tables ``[[key]]``, each parsed into ``sub``
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, fields
from types import MappingProxyType
from typing import Any

from impedance_pbd.errors import InputError

__all__ = ["spec", "parse_table", "check_run_size", "run_limits", "domain_default",
           "argument_default"]

#: Environment variables that raise the limits of :func:`check_run_size`.
MAX_MEMORY_ENV = "IMPEDANCE_PBD_MAX_MEMORY_GB"
MAX_HOURS_ENV = "IMPEDANCE_PBD_MAX_HOURS"
#: Default run-time limit, h.
DEFAULT_MAX_HOURS = 1.0

def spec(kind: str, *, minimum: float | None = None, maximum: float | None = None,
         exclusive_minimum: bool = False, choices: Sequence[str] | None = None,
         length: int | None = None,
         size: int | None = None, sub: type | None = None, allow_inf: bool = False,
         scalar_ok: bool = False, unit: str = "", doc: str = "") -> dict[str, Any]:
    """Field metadata for :func:`parse_table` (see the module docstring).

    Parameters
    ----------
    kind : str
        ``float``, ``int``, ``bool``, ``str``, ``vector``, ``matrix``, ``strings``,
        ``table`` or ``tables``.
    minimum, maximum : float, optional
        Allowed range (``exclusive_minimum`` makes the minimum strict).
    exclusive_minimum : bool
    choices : sequence of str, optional
        Allowed strings.
    length : int, optional
        Required vector length.
    size : int, optional
        Required square-matrix size.
    sub : type, optional
        Dataclass of a sub-table.
    allow_inf : bool
        Accept ``inf``.
    scalar_ok : bool
        Accept a bare number for a vector.
    unit, doc : str
        Documentation.
    """
    return {"kind": kind, "minimum": minimum, "maximum": maximum,
            "exclusive_minimum": exclusive_minimum, "choices": choices, "length": length,
            "size": size, "sub": sub, "allow_inf": allow_inf, "scalar_ok": scalar_ok,
            "unit": unit, "doc": doc}


def domain_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of the domain dataclass ``cls``, as a TOML value.

    A spec table takes its defaults from the class it builds, so each default is
    written once (the domain class's).  Arrays come back as (nested) tuples of
    floats, scalars unchanged.

    Parameters
    ----------
    cls : dataclass type
        E.g. ``MotorFriction``.
    name : str
        A field of ``cls`` with a default or a default factory.
    """
    f = next(f for f in fields(cls) if f.name == name)
    v = f.default if f.default is not MISSING else f.default_factory()  # type: ignore[operator]  # noqa: E501  # a field with a factory when it has no default (the contract above)
    if hasattr(v, "tolist"):
        v = v.tolist()

    def tup(x):
        return tuple(tup(e) for e in x) if isinstance(x, list) else x

    return tup(v)


def argument_default(func: Callable[..., Any], name: str) -> Any:
    """The default of argument ``name`` of the domain function ``func`` (as :func:`domain_default`).

    Parameters
    ----------
    func : callable
        E.g. ``trajectory.point_to_point``.
    name : str
        An argument of ``func`` with a default.
    """
    import inspect

    return inspect.signature(func).parameters[name].default


def _bytes(n: float) -> str:
    for unit, size in (("TiB", 2.0**40), ("GiB", 2.0**30), ("MiB", 2.0**20)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1024:.3g} KiB"


def _duration(sec: float) -> str:
    if sec >= 3600:
        return f"{sec / 3600:.3g} h"
    if sec >= 60:
        return f"{sec / 60:.3g} min"
    return f"{sec:.3g} s"


def run_limits() -> tuple[float, float, str]:
    """Memory (bytes) and run time (s) a run may need on this machine, and where they come from.

    The memory limit is half the machine's physical memory, the run time one
    hour; the environment variables ``IMPEDANCE_PBD_MAX_MEMORY_GB`` and
    ``IMPEDANCE_PBD_MAX_HOURS`` set other values.

    Returns
    -------
    (float, float, str)
        Bytes, seconds, and a phrase naming the source of the limits.
    """
    import os

    try:
        phys = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        phys = 8.0 * 2**30
    mem, hours = 0.5 * phys, DEFAULT_MAX_HOURS
    src = f"half this machine's memory; {MAX_MEMORY_ENV} and {MAX_HOURS_ENV} raise it"
    for env in (MAX_MEMORY_ENV, MAX_HOURS_ENV):
        text = os.environ.get(env)
        if text:
            try:
                v = float(text)
            except ValueError:
                raise InputError(f"{env}: expected a positive number, got {text!r}") from None
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{env}: expected a positive number, got {text!r}")
            if env == MAX_MEMORY_ENV:
                mem = v * 2**30
            else:
                hours = v
    return mem, hours * 3600.0, src


def check_run_size(n_steps: float, bytes_per_step: float, seconds_per_step: float,
                   what: str) -> None:
    """Refuse a run whose memory or run time would be unreasonable on this machine.

    Parameters
    ----------
    n_steps : float
        Number of samples the run produces (may be astronomically large: it
        is never allocated here).
    bytes_per_step : float
        Memory held per sample (every array of the run), bytes.
    seconds_per_step : float
        Run time per sample, s (measured on a 2-core machine, rounded up).
    what : str
        Describes the run in the message, e.g. ``"duration 1e9 s at time_step
        0.001 s (1e12 samples)"``.

    Raises
    ------
    InputError
        ``"<what> would need 14.6 TiB / 55 h; the limit is 11.5 GiB / 1 h (...)"``.
    """
    mem, sec, src = run_limits()
    need_b = float(n_steps) * bytes_per_step
    need_s = float(n_steps) * seconds_per_step
    if need_b > mem or need_s > sec:
        raise InputError(f"{what} would need {_bytes(need_b)} / {_duration(need_s)}; the limit "
                         f"is {_bytes(mem)} / {_duration(sec)} ({src})")


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _describe(v) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _check_range(v: float, m: Mapping[str, Any], where: str) -> float:
    v = float(v)
    if math.isnan(v) or (math.isinf(v) and not m["allow_inf"]):
        raise InputError(f"{where}: expected a finite number, got {v!r}")
    lo, hi = m["minimum"], m["maximum"]
    if lo is not None:
        if m["exclusive_minimum"] and not v > lo:
            raise InputError(f"{where}: expected a number > {lo:g}, got {v!r}")
        if not m["exclusive_minimum"] and not v >= lo:
            raise InputError(f"{where}: expected a number >= {lo:g}, got {v!r}")
    if hi is not None and not v <= hi:
        raise InputError(f"{where}: expected a number <= {hi:g}, got {v!r}")
    return v


def _parse_value(value, m: dict[str, Any] | MappingProxyType[str, Any], where: str):
    kind = m["kind"]
    if kind == "float":
        if not _is_number(value):
            raise InputError(f"{where}: expected a number, got {_describe(value)}")
        return _check_range(value, m, where)
    if kind == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            raise InputError(f"{where}: expected an integer, got {_describe(value)}")
        _check_range(value, m, where)
        return int(value)
    if kind == "bool":
        if not isinstance(value, bool):
            raise InputError(f"{where}: expected true or false, got {_describe(value)}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise InputError(f"{where}: expected a string, got {_describe(value)}")
        if m["choices"] is not None and value not in m["choices"]:
            raise InputError(f"{where}: expected one of {list(m['choices'])}, got {value!r}")
        return value
    if kind == "strings":
        if not isinstance(value, list) or not all(isinstance(s, str) for s in value):
            raise InputError(f"{where}: expected a list of strings, got {_describe(value)}")
        if m["choices"] is not None:
            bad = [s for s in value if s not in m["choices"]]
            if bad:
                raise InputError(f"{where}: expected names from {list(m['choices'])}, "
                                 f"got {bad[0]!r}")
        if m["length"] is not None and len(value) != m["length"]:
            raise InputError(f"{where}: expected {m['length']} strings, got {len(value)}")
        return tuple(value)
    if kind == "vector":
        if m["scalar_ok"] and _is_number(value):
            return (_check_range(value, m, where),) * (m["length"] or 1)
        if not isinstance(value, list) or not all(_is_number(v) for v in value):
            raise InputError(f"{where}: expected a list of numbers, got {_describe(value)}")
        if m["length"] is not None and len(value) != m["length"]:
            raise InputError(f"{where}: expected {m['length']} numbers, got {len(value)}")
        return tuple(_check_range(v, m, where) for v in value)
    if kind == "matrix":
        if _is_number(value):
            return _check_range(value, m, where)
        if isinstance(value, list) and all(_is_number(v) for v in value):
            return tuple(_check_range(v, m | {"minimum": m["minimum"]}, where) for v in value)
        if (isinstance(value, list) and value
                and all(isinstance(r, list) and all(_is_number(v) for v in r) for r in value)):
            n = len(value)
            if any(len(r) != n for r in value) or (m["size"] is not None and n != m["size"]):
                raise InputError(f"{where}: expected a square matrix"
                                 + (f" {m['size']}x{m['size']}" if m["size"] else "")
                                 + f", got {_describe(value)}")
            return tuple(tuple(_check_range(v, m | {"minimum": None}, where) for v in r)
                         for r in value)
        raise InputError(f"{where}: expected a number, a list of numbers or a list of "
                         f"lists, got {_describe(value)}")
    raise ValueError(f"unknown field kind {kind!r}")  # programming error


def _loc(where: str, section: str, key: str | None = None) -> str:
    head = f"{where}: [{section}]" if section else f"{where}:"
    return f"{head} {key}" if key is not None else head


def parse_table(cls: type, table: dict, where: str, section: str = "") -> Any:
    """Parse ``table`` into the frozen dataclass ``cls`` (see the module docstring).

    Parameters
    ----------
    cls : dataclass type
        Fields with :func:`spec` metadata; fields without a default are required.
    table : dict
        The TOML table (as loaded by ``tomllib``).
    where : str
        The file (or other source) for messages, e.g. ``"press.toml"``.
    section : str
        Dotted name of the table (``"controller.free"``); ``""`` for the top level.

    Returns
    -------
    An instance of ``cls``.

    Raises
    ------
    InputError
        One line ``"<where>: [<section>] <key>: expected ..., got ..."``.
    """
    if not isinstance(table, dict):
        raise InputError(f"{_loc(where, section)} expected a table, got {_describe(table)}")
    known = {f.name: f for f in fields(cls) if "kind" in f.metadata}
    unknown = sorted(set(table) - set(known))
    if unknown:
        what = "key" if section else "table or key"
        raise InputError(f"{_loc(where, section)} unknown {what} {unknown[0]!r}; expected one "
                         f"of {sorted(known)}")
    kw = {}
    for name, f in known.items():
        m = f.metadata
        if name in table:
            v = table[name]
            if m["kind"] == "table":
                sub = f"{section}.{name}" if section else name
                if not isinstance(v, dict):
                    raise InputError(f"{_loc(where, section, name)}: expected a table, got "
                                     f"{_describe(v)}")
                kw[name] = parse_table(m["sub"], v, where, sub)
            elif m["kind"] == "tables":
                sub = f"{section}.{name}" if section else name
                if not isinstance(v, list) or not all(isinstance(e, dict) for e in v):
                    raise InputError(f"{_loc(where, section, name)}: expected an array of "
                                     f"tables [[{sub}]], got {_describe(v)}")
                kw[name] = tuple(parse_table(m["sub"], e, where, f"{sub}[{i}]")
                                 for i, e in enumerate(v))
            else:
                kw[name] = _parse_value(v, m, _loc(where, section, name))
        elif f.default is MISSING and f.default_factory is MISSING:
            raise InputError(f"{_loc(where, section, name)}: required key is missing")
    try:
        return cls(**kw)
    except InputError as exc:
        raise InputError(f"{_loc(where, section)} {exc}") from None
