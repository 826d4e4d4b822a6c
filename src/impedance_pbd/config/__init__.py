"""Configuration files: the reusable TOML validator and the one loader of every dialect.

Both dialects -- simulation scenarios (:mod:`impedance_pbd.scenarios`) and
task files (:mod:`impedance_pbd.pipeline`) -- declare frozen dataclasses
whose fields carry a :func:`spec`, and parse their tables with
:func:`parse_table`: unknown keys, wrong types and out-of-range values are one
line naming the file, the table and the key.  A :class:`Dialect` reads text,
a built-in name or a path of one dialect (``scenarios.SCENARIO``,
``pipeline._task.TASK``).  :func:`domain_default` and :func:`argument_default`
give a spec field the default of the domain class or function it feeds.
:func:`check_run_size` refuses a run whose memory or time would exceed this
machine's limits.
"""

from impedance_pbd.config._load import Dialect
from impedance_pbd.config._validate import (
    argument_default,
    check_run_size,
    domain_default,
    parse_table,
    run_limits,
    spec,
)

__all__ = ["spec", "parse_table", "check_run_size", "run_limits", "domain_default",
           "argument_default", "Dialect"]
