"""Scenario files (TOML) and the built-in scenarios of the thesis.

A scenario describes one simulation: robot, plant options, environment,
controller, references and optionally a virtual hand; the schema is in
:mod:`impedance_pbd.scenarios._schema` (every key, unit and default) and the
reusable validator in :mod:`impedance_pbd.config._validate`.

Functions
---------
builtin_names()             the built-in scenarios
builtin_text(name)          a built-in scenario's TOML
load_scenario(name_or_path) parse and validate (InputError naming file and key)
parse_scenario(text, where)
build_simulation(scenario)  -> (SimulationSetup, InitialState, ReferenceInputs)
simulate_scenario(scenario) -> SimResult
summarize_simulation(result, axes)  the figures of ``simulate``'s summary.json
controlled_axes(scenario)   the Cartesian axes with a reference
run_scenario(name_or_path)  load + simulate
parse_table, spec           the validator, for other file sections
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from impedance_pbd.config._validate import parse_table, spec
from impedance_pbd.scenarios._build import (
    build_simulation,
    controlled_axes,
    simulate_scenario,
    summarize_simulation,
    time_grid,
)
from impedance_pbd.scenarios._load import (
    builtin_names,
    builtin_text,
    load_scenario,
    parse_scenario,
)
from impedance_pbd.scenarios._schema import Scenario

if TYPE_CHECKING:
    from pathlib import Path

    from impedance_pbd.simulation import SimResult

__all__ = [
    "Scenario",
    "build_simulation",
    "controlled_axes",
    "builtin_names",
    "builtin_text",
    "load_scenario",
    "parse_scenario",
    "parse_table",
    "run_scenario",
    "simulate_scenario",
    "spec",
    "summarize_simulation",
    "time_grid",
]


def run_scenario(source: str | Path) -> SimResult:
    """Load and simulate a scenario.

    Parameters
    ----------
    source : str or Path
        Built-in scenario name or path of a scenario TOML file.

    Returns
    -------
    SimResult
    """
    sc = source if isinstance(source, Scenario) else load_scenario(source)
    return simulate_scenario(sc)
