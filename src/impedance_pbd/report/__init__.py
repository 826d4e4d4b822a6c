"""Figures (matplotlib) and the self-contained HTML report (with plotly time series).

Every ``plot_*`` function draws into an optional ``fig`` (or ``ax``) and returns
a :class:`matplotlib.figure.Figure`; nothing is saved unless the caller asks
(:func:`figure_to_png`, or ``fig.savefig``), and no figure goes through pyplot:
importing this package never changes matplotlib's backend, so the figures show
inline in a notebook and save anywhere.  matplotlib and plotly are imported
lazily, when a figure is made.

>>> from impedance_pbd.report import plot_replay            # doctest: +SKIP
>>> fig = plot_replay(result, result.replays[1])              # doctest: +SKIP
"""

from impedance_pbd.report._html import HtmlReport, figure_to_png
from impedance_pbd.report._perception_figures import (
    direction_angles,
    perception_figures,
    plot_contact_directions,
    plot_force,
    plot_output,
    plot_parameter_block,
    plot_speed,
    write_perception_figures,
)
from impedance_pbd.report._pipeline_figures import (
    interactive_demonstration,
    interactive_identification,
    interactive_replay,
    plot_demonstration,
    plot_errors,
    plot_replay,
    plot_stiffness_schedule,
    write_pipeline_report,
)
from impedance_pbd.report._sim_figures import (
    plot_cartesian_errors,
    plot_cartesian_tracking,
    plot_contact_errors,
    plot_contact_forces,
    plot_contact_positions,
    plot_force_and_phase,
    plot_joint_tracking,
    plot_reference_profile,
    result_overview_figures,
    write_reproduction_figures,
    write_result_overview,
)

__all__ = [
    "HtmlReport", "figure_to_png",
    "plot_force", "plot_speed", "plot_parameter_block", "plot_output",
    "plot_contact_directions", "direction_angles", "perception_figures",
    "write_perception_figures",
    "plot_demonstration", "plot_replay", "plot_stiffness_schedule", "plot_errors",
    "interactive_demonstration", "interactive_identification", "interactive_replay",
    "write_pipeline_report",
    "plot_joint_tracking", "plot_cartesian_tracking", "plot_cartesian_errors",
    "plot_reference_profile", "plot_contact_positions", "plot_contact_forces",
    "plot_contact_errors", "plot_force_and_phase", "result_overview_figures",
    "write_result_overview", "write_reproduction_figures",
]
