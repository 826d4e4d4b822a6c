"""Demonstration logs: the type, readers, writers and their validation.

A log is a table with a header line and the columns ``t,x,y,z,fx,fy,fz``:
time in s (strictly increasing, uniformly sampled -- every interval within
1 % of the median), the end-effector position in the base frame in m, and
the force the end-effector exerts *on the environment* in the base frame in N
(pressing down on a floor whose outward normal is +z gives ``fz < 0``; a
sensor that reports the reaction force must be negated).  Other columns are
ignored by the analysis (numeric ones are kept in ``DemonstrationLog.extra``).
CSV (``.csv``), gzipped CSV (``.csv.gz``) and Parquet (``.parquet``) are read
and written; the suffix picks the format.

Bad input raises :class:`impedance_pbd.InputError` with one line naming the
file, the line (CSV, header = line 1) or row (Parquet) and the column.
"""

from impedance_pbd.logs._files import log_format, read_log, write_log, write_table
from impedance_pbd.logs._log import (
    REQUIRED_COLUMNS,
    TIME_TOLERANCE,
    DemonstrationLog,
    validate_samples,
)

__all__ = [
    "DemonstrationLog",
    "read_log",
    "write_log",
    "write_table",
    "log_format",
    "validate_samples",
    "REQUIRED_COLUMNS",
    "TIME_TOLERANCE",
]
