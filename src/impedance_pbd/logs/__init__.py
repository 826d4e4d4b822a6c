"""Demonstration logs: the type, readers, writers and their validation.

A log is a table with a header line and the columns ``t,x,y,z,fx,fy,fz``:
time in s (strictly increasing, uniformly sampled -- every interval within
1 % of the median; :func:`read_log` resamples jittered timestamps onto a
uniform grid with a warning, and refuses gaps of more than ``MAX_GAP``
intervals), the end-effector position in the base frame in m, and
the force the end-effector exerts *on the environment* in the base frame in N
(pressing down on a floor whose outward normal is +z gives ``fz < 0``; a
sensor that reports the reaction force must be negated).  Other columns are
ignored by the analysis (numeric ones are kept in ``DemonstrationLog.extra``).
CSV (``.csv``), gzipped CSV (``.csv.gz``) and Parquet (``.parquet``) are read
and written; the suffix picks the format.

Bad input raises :class:`impedance_pbd.InputError` with one line naming the
file, the line (CSV, header = line 1) or row (Parquet) and the column;
doubtful input (a likely unit mistake, a resampled log) issues an
:class:`impedance_pbd.errors.InputWarning`.

Other sources -- CSV/Parquet with other column names and units, ROS 1 bags,
ROS 2 bags (sqlite3, MCAP), HDF5 -- are read by :func:`read_source` with
:class:`SourceOptions` (or a TOML log profile, :func:`load_profile`) into the
same canonical log, with a conversion report; the bag and HDF5 readers need
the ``robot`` extra (``rosbags``, ``h5py``).
"""

from impedance_pbd.logs._align import Stream, StreamStats, align_streams
from impedance_pbd.logs._files import log_format, read_log, write_log, write_table
from impedance_pbd.logs._hdf5 import list_demos
from impedance_pbd.logs._log import (
    MAX_FORCE,
    MAX_GAP,
    MAX_POSITION,
    MAX_SAMPLE_TIME,
    MIN_SAMPLE_TIME,
    ORIENTATION_COLUMNS,
    REQUIRED_COLUMNS,
    TIME_TOLERANCE,
    TORQUE_COLUMNS,
    WARN_POSITION,
    WARN_SAMPLE_TIME,
    DemonstrationLog,
    check_time,
    resample_uniform,
    unit_warnings,
    validate_samples,
)
from impedance_pbd.logs._ros import list_topics
from impedance_pbd.logs._source import (
    SourceOptions,
    load_profile,
    parse_column_map,
    profile_text,
    read_source,
    report_lines,
    source_kind,
)
from impedance_pbd.logs._synthetic import RecordingSpec, write_recording

__all__ = [
    "read_source",
    "SourceOptions",
    "load_profile",
    "profile_text",
    "parse_column_map",
    "report_lines",
    "source_kind",
    "list_topics",
    "list_demos",
    "Stream",
    "StreamStats",
    "align_streams",
    "RecordingSpec",
    "write_recording",
    "DemonstrationLog",
    "read_log",
    "write_log",
    "write_table",
    "log_format",
    "validate_samples",
    "check_time",
    "resample_uniform",
    "unit_warnings",
    "REQUIRED_COLUMNS",
    "ORIENTATION_COLUMNS",
    "TORQUE_COLUMNS",
    "TIME_TOLERANCE",
    "MAX_POSITION",
    "MAX_FORCE",
    "MAX_SAMPLE_TIME",
    "MIN_SAMPLE_TIME",
    "MAX_GAP",
    "WARN_POSITION",
    "WARN_SAMPLE_TIME",
]
