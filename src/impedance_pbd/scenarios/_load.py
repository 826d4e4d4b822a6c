"""Loading scenario files and the built-in scenarios shipped with the package."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from impedance_pbd.config._validate import parse_table
from impedance_pbd.errors import InputError
from impedance_pbd.scenarios._schema import Scenario

__all__ = ["builtin_names", "builtin_text", "parse_scenario", "load_scenario"]


def _builtin_dir():
    return resources.files("impedance_pbd.scenarios") / "builtin"


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    return sorted(p.name[:-5] for p in _builtin_dir().iterdir() if p.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    """The TOML text of a built-in scenario.

    Parameters
    ----------
    name : str
        Built-in scenario name (see :func:`builtin_names`).

    Returns
    -------
    str
    """
    if name not in builtin_names():
        raise InputError(f"unknown scenario {name!r}; built-in scenarios: {builtin_names()}")
    return (_builtin_dir() / f"{name}.toml").read_text(encoding="utf-8")


def parse_scenario(text: str, where: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text; ``where`` names the source in errors."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: invalid TOML ({exc})") from None
    import dataclasses

    return dataclasses.replace(parse_table(Scenario, data, where), source=where)


def load_scenario(source: str | Path) -> Scenario:
    """A built-in scenario by name, or a scenario file by path.

    Parameters
    ----------
    source : str or Path
        Built-in name or path of a TOML file.

    Returns
    -------
    Scenario
        Validated; bad files raise :class:`~impedance_pbd.InputError`.
    """
    s = str(source)
    if not s.endswith(".toml") and s in builtin_names():
        return parse_scenario(builtin_text(s), f"{s}.toml")
    path = Path(s)
    if not path.is_file():
        raise InputError(f"{s}: no such scenario file or built-in scenario "
                         f"(built-in: {', '.join(builtin_names())})")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{s}: cannot read ({exc})") from None
    return parse_scenario(text, path.name)
