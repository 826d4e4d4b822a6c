"""Loading scenario files and the built-in scenarios shipped with the package.

The scenario dialect of the one TOML loader (:class:`impedance_pbd.config._load.Dialect`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from impedance_pbd.config._load import Dialect
from impedance_pbd.scenarios._schema import Scenario

__all__ = ["builtin_names", "builtin_text", "parse_scenario", "load_scenario", "SCENARIO"]


def _finish(data: dict, sc: Scenario | None, where: str) -> Scenario | None:
    return None if sc is None else dataclasses.replace(sc, source=where)


#: Simulation scenarios (``impedance-pbd simulate``), built-ins in ``scenarios/builtin``.
SCENARIO = Dialect("scenario", Scenario, "impedance_pbd.scenarios", "builtin", "scenario",
                   finish=_finish, where_is_name=True)


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    return SCENARIO.builtin_names()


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
    return SCENARIO.builtin_text(name)


def parse_scenario(text: str, where: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text; ``where`` names the source in errors."""
    return SCENARIO.parse(text, where)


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
    return SCENARIO.load(source)
