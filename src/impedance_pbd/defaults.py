"""The one table of defaults shared by the library, the task files and the CLI.

Every layer that needs one of these values (``EstimatorParams``, the task
scenario's ``[identification]`` and ``[design]`` tables, ``identify``,
``design_plan``, the command-line options) takes it from here, so a default is
written once.  Units are SI.  Where a value comes from the thesis the
equation or experiment is named (see ``docs/theory.md``).

Where two layers used to disagree the value that won is the thesis's general
one; a task file that mirrors a particular experiment sets its own value
explicitly (``wipe-laboratory`` sets ``k_f = 150`` N/m, experiment C8's K_zz,
against the general (F.3) value 200 N/m).
"""

from __future__ import annotations

__all__ = [
    "K_V", "B_V", "X_H", "T_H", "A_EXPERIMENT", "U", "FORCE_THRESHOLD",
    "NOISE_FLOOR_FRACTION", "PREFILTER_HZ", "FORCE_NOISE", "TOOL_WEIGHT", "K_F", "K_P",
    "HYSTERESIS_HIGH", "HYSTERESIS_LOW",
    "POSITION_FILTER_HZ", "FORCE_FILTER_HZ", "PLAN_RATE_HZ", "MERGE_GAP", "MIN_CONTACT",
    "SETPOINT_RAMP", "SETPOINT_RAMP_OUT", "APPROACH_SPEED", "APPROACH_BAND", "APPROACH_DEPTH",
    "APPROACH_CATCH_UP", "APPROACH_LOOKBACK", "INERTIAL_LEAD", "INERTIAL_LEAD_HZ",
    "EXCITATION_SNR", "EXCITATION_MIN",
    "FRICTION_CONE_MU", "CONFIDENCE", "SAMPLE_TIME", "RESET_MARGIN", "MAX_KAPPA_WINDOW",
    "NUMERICAL_FLOOR", "MAX_FORCE_ERROR", "MAX_IMPACT", "MAX_CONTACT_LOSSES",
    "MAX_POSITION_ERROR", "GRAVITY", "ENV_STIFFNESS", "ENV_DAMPING", "IK_TOLERANCE",
    "GRAVITY_ITERATIONS", "CONTROLLED_AXES", "FIGURE_WORKERS",
]

# --- virtual soft finger and estimator (thesis section 3, experiments F.3) -------
K_V = 700.0  # N/m, virtual finger stiffness
B_V = 10.0  # N s/m, virtual finger damping
X_H = 0.02  # m, half-life distance of the forgetting (3.32)
T_H = 1.0  # s, half-life time of the forgetting (3.32)
A_EXPERIMENT = 0.5  # -, size of the confidence ellipsoid (3.28) in the experiments
U = 0.1  # -, distance to the referential past instant (3.36)
SAMPLE_TIME = 1e-3  # s, the thesis's 1 kHz
CONTROLLED_AXES = (0, 2)  # x and z: the plane the thesis's 2-joint arms move in
GRAVITY = (0.0, 0.0, -9.81)  # m/s^2, gravity in the base frame (z up)
FORCE_THRESHOLD = 0.5  # N, contact threshold of Method 1 (experiment F.3)
# least no-contact level as a fraction of FORCE_THRESHOLD (2.5 mN: an F/T sensor's resolution)
NOISE_FLOOR_FRACTION = 0.005  # -
PREFILTER_HZ = 50.0  # Hz, zero-phase 4th-order low-pass before identification
FORCE_NOISE = 0.05  # N, standard deviation of the simulated F/T sensor's noise
TOOL_WEIGHT = 0.95  # N, weight of the laboratory setup's tool on the F/T sensor (appendix D.1)

# --- environment, arm and controller numerics ---------------------------------------
ENV_STIFFNESS = 5e4  # N/m, the simulated wall's k_E (table 5.1)
ENV_DAMPING = 25.0  # N s/m, its b_E (table 5.1)
IK_TOLERANCE = 1e-6  # m, largest accepted tip-position error of an inverse-kinematics solution
GRAVITY_ITERATIONS = 5  # fixed-point iterations of q_bar(theta) (5.10)-(5.11)

# --- plausibility and excitation (beyond the thesis, docs/theory.md) ------------
EXCITATION_SNR = 3.0  # -, a direction is excited when its slow motion exceeds this x its noise
EXCITATION_MIN = 1e-5  # m, ... and this RMS amplitude (resolution of any real sensor)
FRICTION_CONE_MU = 1.0  # -, widest friction cone the normal/force cross-check accepts
CONFIDENCE = 0.95  # -, coverage of the reported confidence intervals
RESET_MARGIN = 0.5  # -, post-reset margin of the model-mismatch test (scale of forgetting)
MAX_KAPPA_WINDOW = 10.0  # s, longest stored look-back for kappa (3.36)
NUMERICAL_FLOOR = 1e-12  # -, rcond, reset and residual floors of the estimator's solves

# --- design of the replay (appendix F.3) -----------------------------------------
K_F = 200.0  # N/m, stiffness along the contact normal (F.3)
K_P = 2000.0  # N/m, stiffness across it (F.3)
HYSTERESIS_HIGH = 2.5  # N, contact-transition threshold up (C8)
HYSTERESIS_LOW = 0.5  # N, contact-transition threshold down (C8)
POSITION_FILTER_HZ = 20.0  # Hz, zero-phase smoothing of the demonstrated positions
FORCE_FILTER_HZ = 5.0  # Hz, zero-phase smoothing of the demonstrated forces
PLAN_RATE_HZ = 100.0  # Hz, rate of the replay plan (1 kHz log downsampled by 10)
MERGE_GAP = 0.1  # s, contact segments closer than this form one constrained span
MIN_CONTACT = 0.2  # s, shorter constrained spans are touches, replayed as free motion
SETPOINT_RAMP = 0.5  # s, fade-in of the (F.4) offset
SETPOINT_RAMP_OUT = 0.03  # s, fade-out of the (F.4) offset
# guarded approach (beyond the thesis, docs/theory.md §4.6): the setpoint crosses the band
# [-APPROACH_BAND, +APPROACH_DEPTH] around the identified surface at APPROACH_SPEED at most,
# then catches up with the designed setpoint at APPROACH_CATCH_UP at most; 0 = off
APPROACH_SPEED = 0.0  # m/s, normal approach speed within the band (0: the literal design)
APPROACH_BAND = 0.002  # m, band above the identified surface
APPROACH_DEPTH = 0.001  # m, band below it
APPROACH_CATCH_UP = 0.1  # m/s, largest normal speed of the catch-up after the band
APPROACH_LOOKBACK = 0.5  # s, the guard starts this long before a span (or at the previous end)
# inertial lead (beyond the thesis, docs/theory.md §4.6): the constrained setpoint leads by
# K_x^-1 of the force the arm's inertia needs along the demonstrated path; False = off
INERTIAL_LEAD = False
INERTIAL_LEAD_HZ = 4.0  # Hz, low-pass of the path for the lead (below the 8-12 Hz tremor)

# --- acceptance criteria of a replay (``sweep``; beyond the thesis) ---------------
MAX_FORCE_ERROR = 0.2  # -, steady force error / demonstrated force
MAX_IMPACT = 50.0  # N, impact peak
MAX_CONTACT_LOSSES = 0  # contact losses in the constrained phase
MAX_POSITION_ERROR = 0.005  # m, steady tangential position error

# --- report -----------------------------------------------------------------------
FIGURE_WORKERS = 2  # processes drawing the report's PNG figures (forked where possible)
