"""Impedance perception: identify a local linear contact model from a demonstration.

After Kikuuwe & Yoshikawa (ICRA 2002) as used in Denasi (2009), Section 3.3,
Appendix F.3 (docs/theory.md §2).

Notation (SI units; ``d`` identified Cartesian components, ``n = 1 + 3d``)
---------------------------------------------------------------------------
p_r           real end-effector position, base frame (m)
f             force applied by the end-effector *to* the environment (N); a
              sensor's reaction force must be negated
K_v, B_v      virtual-soft-finger stiffness (N/m) and damping (N s/m) (3.6)
dp_v, p       VSF displacement and identification position p = p_r + dp_v (3.7);
              Tustin-discretised, started at static equilibrium
c, K, B, M    bias (N), stiffness (N/m), damping (N s/m), inertia (kg) of the
              local model f = c + K p + B p' + M p'' (3.5)
Theta_I       [c^T; K^T; B^T; M^T], shape (n, d) (3.18); element [1 + a, b] of
              the K block is dF_b/dp_a (the thesis's figure label K_ab)
Theta         T Theta_I (3.16), T = blockdiag(4, T_1 kron I_d) (3.17)
phi_k         f_k + 2 f_{k-1} + f_{k-2} (3.14), model output
psi_k         [1, p_k, p_{k-1}, p_{k-2}] (3.15); the estimator uses the
              better-conditioned psi_I = T^T psi (docs/theory.md §2.3), so Theta_I directly
R, Q, F       weighted sums (3.20), recursions (3.33)-(3.35)
S             residual matrix F - Q^T R^{-1} Q (3.25)
X_H, T_H      half-lives of forgetting in space (m) and time (s) (3.32)
du_k, r_k     distance on the scale of forgetting and factor 2^-du (3.31)-(3.32)
A             size of the confidence ellipsoid (3.28); sigma = sqrt(A S_bb
              [R^{-1}]_rr) is the half-width of every element (3.29, docs/theory.md §2.5)
U, kappa      look-back distance and referential past instant (3.36)
e             model-mismatch measure (3.41); a discontinuity at kappa_c is
              detected at k_c when e > 1 for every k in kappa_c+1..k_c
n, k_f, k_p   contact normal (F.2), controller stiffness along / across it (F.3)

Public API
----------
EstimatorParams, RecursiveEstimator (step / run), run_recursive,
RecursiveResult, StepOutput, Discontinuity, batch_estimate, BatchEstimate,
identify, Identification, Segment, virtual_soft_finger, contact_normal,
contact_directions, normal_stiffness, environment_stiffness, surface_point,
stiffness_design, replay_setpoint, tustin_matrix, theta_from_theta_I,
theta_I_from_theta, split_theta_I, PlaneContactScenario (synthetic data).

Beyond the thesis (its section 7.2, issue 14; opt-in): friction_batch,
friction_recursive, friction_aware_fit (Coulomb + viscous friction along the
surface and the normal impedance with it removed; ``identify(...,
friction=True)``); fit_contact_models, fit_kelvin_voigt, fit_hunt_crossley
(nonlinear least squares along the normal with a BIC model choice;
``identify(..., contact_models=True)``); kalman_states, kalman_smooth,
kalman_batch (Kalman/RTS velocity and acceleration, noise from the data;
``identify(..., velocity="kalman")``).
"""

from impedance_pbd.perception._batch import BatchEstimate, batch_estimate, batch_from_vsf
from impedance_pbd.perception._design import (
    contact_directions,
    contact_normal,
    environment_stiffness,
    normal_stiffness,
    normal_stiffness_uncertainty,
    orient_normal,
    replay_setpoint,
    stiffness_design,
    surface_point,
)
from impedance_pbd.perception._friction import (
    FrictionAwareFit,
    FrictionEstimate,
    FrictionTrack,
    friction_aware_fit,
    friction_batch,
    friction_force,
    friction_recursive,
    friction_regressors,
    friction_setpoint_offset,
    tip_velocity,
)
from impedance_pbd.perception._identify import (
    LAYOUT_NOTE,
    Identification,
    Segment,
    data_axes,
    force_boundaries,
    identify,
    no_contact_level,
)
from impedance_pbd.perception._kalman import (
    KalmanBatch,
    KalmanStates,
    kalman_batch,
    kalman_smooth,
    kalman_states,
    measurement_noise,
)
from impedance_pbd.perception._nonlinear import (
    ContactModelFit,
    fit_contact_models,
    fit_hunt_crossley,
    fit_kelvin_voigt,
)
from impedance_pbd.perception._params import EstimatorParams, parse_axes
from impedance_pbd.perception._recursive import (
    Discontinuity,
    RecursiveEstimator,
    RecursiveResult,
    StepOutput,
    parameter_names,
    run_recursive,
)
from impedance_pbd.perception._regression import (
    join_theta_I,
    model_output,
    regressor,
    regressor_I,
    split_theta_I,
    theta_from_theta_I,
    theta_I_from_theta,
    tustin_block,
    tustin_matrix,
    tustin_matrix_inverse,
)
from impedance_pbd.perception._synthetic import PlaneContactScenario
from impedance_pbd.perception._vsf import virtual_soft_finger

__all__ = [
    "data_axes",
    "force_boundaries",
    "no_contact_level",
    "EstimatorParams",
    "parse_axes",
    "RecursiveEstimator",
    "RecursiveResult",
    "StepOutput",
    "Discontinuity",
    "run_recursive",
    "parameter_names",
    "BatchEstimate",
    "batch_estimate",
    "batch_from_vsf",
    "Identification",
    "Segment",
    "identify",
    "LAYOUT_NOTE",
    "virtual_soft_finger",
    "contact_normal",
    "orient_normal",
    "contact_directions",
    "normal_stiffness",
    "normal_stiffness_uncertainty",
    "environment_stiffness",
    "surface_point",
    "stiffness_design",
    "replay_setpoint",
    "tustin_block",
    "tustin_matrix",
    "tustin_matrix_inverse",
    "model_output",
    "regressor",
    "regressor_I",
    "theta_from_theta_I",
    "theta_I_from_theta",
    "split_theta_I",
    "join_theta_I",
    "PlaneContactScenario",
    "FrictionEstimate",
    "FrictionTrack",
    "FrictionAwareFit",
    "friction_batch",
    "friction_recursive",
    "friction_aware_fit",
    "friction_force",
    "friction_regressors",
    "tip_velocity",
    "friction_setpoint_offset",
    "ContactModelFit",
    "fit_contact_models",
    "fit_kelvin_voigt",
    "fit_hunt_crossley",
    "KalmanStates",
    "KalmanBatch",
    "kalman_states",
    "kalman_smooth",
    "kalman_batch",
    "measurement_noise",
]
