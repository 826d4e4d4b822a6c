"""Passivity-based impedance control of flexible-joint arms (docs/theory.md §4).

Glossary (thesis notation): theta motor positions (rad, link side), q link
positions, tau joint torque K (theta - q), tau_m motor torque, B rotor
inertia, B_theta inertia scaling (0 < B_theta <= B; B_theta < B is negative
joint-torque feedback), K_theta / D_theta joint stiffness / damping of the
controller, K_x / D_x Cartesian stiffness / damping, q_bar(theta) static
link-position estimate (4.15), g_bar(theta) = g(q_bar(theta)) gravity
compensation on motor positions, Q hysteresis switch, s its filtered value.

Laws
----
joint                (4.9)-(4.10)  tau_m = B B_th^-1 u + (I - B B_th^-1) tau,
                     u = -K_th (th - th_ref) - D_th (thd - thd_ref) + B_th thdd_ref + g_bar
cartesian            (4.23)-(4.24) u = -J_c^T (K_x (x_c - x_ref) + D_x (J_c thd - xd_ref)) + ...
joint-approximation  (4.30)        u = -J^T K_x J (th - th_ref) - D_th (thd - thd_ref) + ...
gravity              zero-gravity mode, u = g_bar(theta)

with x_c, J_c = Lambda(q_bar(theta)) and its exact gradient (default, passive
and link-accurate), Lambda(q_bar) with J(q_bar), or Lambda(theta), J(theta)
(the literal (4.24)); see :data:`ERROR_MODES`.
"""

from impedance_pbd.control._cartesian_n import (
    CartesianGainsN,
    cartesian_input_n,
    link_side_pose_n,
    motor_torque_n,
    quaternion_error,
    static_link_position_n,
    task_potential_n,
)
from impedance_pbd.control._equilibrium import Equilibrium, exact_equilibrium
from impedance_pbd.control._gains import (
    AXES,
    ERROR_MODES,
    GRAVITY_MODES,
    LAWS,
    ControllerConfig,
    ImpedanceGains,
    Transition,
    axis_mask,
    normal_tangential_stiffness,
)
from impedance_pbd.control._laws import (
    ControlReference,
    control_input,
    controller_torque,
    link_side_pose,
    motor_gravity,
    motor_reference,
    motor_torque,
    static_link_position,
)
from impedance_pbd.control._steady_state import (
    apparent_stiffness,
    steady_state_directional,
    steady_state_isotropic,
)
from impedance_pbd.control._transition import (
    ForceHysteresis,
    blend_gains,
    gain_filter_derivative,
    hysteresis_step,
)

__all__ = [
    "CartesianGainsN",
    "cartesian_input_n",
    "link_side_pose_n",
    "motor_torque_n",
    "quaternion_error",
    "static_link_position_n",
    "task_potential_n",
    "AXES",
    "ERROR_MODES",
    "GRAVITY_MODES",
    "LAWS",
    "ControlReference",
    "ControllerConfig",
    "Equilibrium",
    "ForceHysteresis",
    "ImpedanceGains",
    "Transition",
    "apparent_stiffness",
    "axis_mask",
    "blend_gains",
    "control_input",
    "controller_torque",
    "exact_equilibrium",
    "gain_filter_derivative",
    "hysteresis_step",
    "link_side_pose",
    "motor_gravity",
    "motor_reference",
    "motor_torque",
    "normal_tangential_stiffness",
    "static_link_position",
    "steady_state_directional",
    "steady_state_isotropic",
]
