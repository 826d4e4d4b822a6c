"""The controller's flat layouts (gain set, settings, references), defined once.

Each is a :class:`~impedance_pbd._flat.FlatLayout`; the packers
(:meth:`ImpedanceGains.flat <impedance_pbd.control.ImpedanceGains.flat>`,
:meth:`ControllerConfig.kernel_params
<impedance_pbd.control.ControllerConfig.kernel_params>`,
``simulation._runner.pack_inputs``) fill them by field name, and the compiled
kernels (``control/_kernels.py``, ``simulation/_kernel.py``) read them through
the offset constants below.  Matrices are stored row-major.  Imports numpy
only (no numba), so that configuration code can use the tables cheaply.
"""

from __future__ import annotations

from impedance_pbd._flat import FlatLayout

__all__ = ["GAIN", "CTRL", "REF", "GAIN_NPARAM", "CTRL_NPARAM", "REF_NPARAM"]

# One gain set of (4.9)-(4.10), (4.24), (4.30).
GAIN = FlatLayout("gain set", (
    ("K_x", 9, "Cartesian stiffness K_x, 3x3, N/m"),
    ("D_x", 9, "Cartesian damping D_x, 3x3, N s/m"),
    ("K_theta", 4, "joint stiffness K_theta, 2x2, N m/rad"),
    ("D_theta", 4, "joint damping D_theta, 2x2, N m s/rad"),
    ("B_theta", 2, "inertia scaling B_theta of (4.9), kg m^2"),
))
GAIN_NPARAM = GAIN.size
G_KX, G_DX, G_KTH, G_DTH, G_BTH = GAIN.offsets("K_x", "D_x", "K_theta", "D_theta", "B_theta")

# Controller settings; ids as in control._gains (LAWS, GRAVITY_MODES, ...).
CTRL = FlatLayout("controller", (
    ("law", 1, "control law id (LAWS)"),
    ("gravity", 1, "gravity compensation id (GRAVITY_MODES)"),
    ("iterations", 1, "gravity iterations n of (5.11) (Newton steps for the Newton solver)"),
    ("error_at", 1, "where the Cartesian error is evaluated (ERROR_MODES)"),
    ("transition", 1, "contact-transition control enabled (0/1)"),
    ("initial_q", 1, "initial hysteresis switch Q (0/1)"),
    ("sampled", 1, "sampled controller with zero-order hold (0/1)"),
    ("ratio", 1, "integration steps per controller sample"),
    ("force_high", 1, "f_thres,high of the hysteresis, N"),
    ("force_low", 1, "f_thres,low of the hysteresis, N"),
    ("omega_n", 1, "omega_n of the gain filter (5.1), rad/s"),
    ("zeta", 1, "zeta of the gain filter (5.1)"),
    ("solver", 1, "q_bar solver id (SOLVERS: 0 fixed point, 1 Newton)"),
))
CTRL_NPARAM = CTRL.size
(C_LAW, C_GRAVITY, C_ITERATIONS, C_ERROR_AT, C_TRANSITION, C_INITIAL_Q, C_SAMPLED, C_RATIO,
 C_FORCE_HIGH, C_FORCE_LOW, C_OMEGA_N, C_ZETA, C_SOLVER) = CTRL.offsets(*(f.name for f in
                                                                          CTRL.fields))

# References at one instant (one row of the simulator's reference table).
REF = FlatLayout("references", (
    ("x_ref", 3, "Cartesian reference x_ref, m"),
    ("xd_ref", 3, "its velocity, m/s"),
    ("theta_ref", 2, "motor-side reference theta_ref, rad"),
    ("thetad_ref", 2, "its velocity, rad/s"),
    ("thetadd_ref", 2, "its acceleration (feed-forward B_theta thetadd_ref), rad/s^2"),
    ("hand_position", 3, "virtual hand's path (simulator only), m"),
    ("hand_velocity", 3, "its velocity, m/s"),
))
REF_NPARAM = REF.size
R_X, R_XD, R_TH, R_THD, R_THDD, R_HAND_X, R_HAND_XD = REF.offsets(*(f.name for f in
                                                                   REF.fields))
