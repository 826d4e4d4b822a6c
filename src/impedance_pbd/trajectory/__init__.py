"""Reference trajectories and setpoint design.

Glossary (thesis notation): x_ref reference position (Cartesian, m) or
theta_ref / q_ref (joint, rad); omega_n, zeta natural frequency (rad/s) and
damping of the point-to-point filter (5.4); v_max, a_max speed and
acceleration limits of the trapezoidal profile (docs/theory.md §5.2); x_E restitution
point of the surface, n its normal, k_f the controller stiffness along n,
k_E the environment stiffness (6.5)-(6.9).

Time series are ``(n_samples, n_dims)`` arrays in a :class:`ReferenceTrajectory`.

Functions
---------
point_to_point        step setpoints smoothed by the 4th-order filter (5.4)
trapezoid             one straight-line move with a trapezoidal velocity profile
trapezoid_waypoints   trapezoidal moves chained through waypoints
trapezoid_duration    moving time t_f of the trapezoidal/triangular profile
constrained_setpoint  x_ref for a desired tangential position and normal force
filter_state_matrices state-space form (A, B) of the filter (5.4)
"""

from impedance_pbd.trajectory._point_to_point import filter_state_matrices, point_to_point
from impedance_pbd.trajectory._reference import ReferenceTrajectory
from impedance_pbd.trajectory._setpoint import constrained_setpoint
from impedance_pbd.trajectory._trapezoid import (
    trapezoid,
    trapezoid_duration,
    trapezoid_waypoints,
)

__all__ = [
    "ReferenceTrajectory",
    "constrained_setpoint",
    "filter_state_matrices",
    "point_to_point",
    "trapezoid",
    "trapezoid_duration",
    "trapezoid_waypoints",
]
