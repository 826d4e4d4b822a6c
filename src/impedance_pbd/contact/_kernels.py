"""Compiled (numba) contact-force kernel; the plain version is
:meth:`impedance_pbd.contact.Environment.force_on_robot` (tested against it).

``contact_force(env, x0, x1, x2, v0, v1, v2) -> (f0, f1, f2, fn)``: force on the
robot ``f_ext`` (N) and normal-force magnitude ``fn >= 0`` (unilateral law) for
the parameter layout :data:`impedance_pbd.contact._models.ENV`, read by field.
"""

from __future__ import annotations

import math

from numba import njit

from impedance_pbd.contact._models import (
    E_DAMPING,
    E_EXPONENT,
    E_MODEL,
    E_MU,
    E_NORMAL,
    E_POINT,
    E_STIFFNESS,
    E_UNILATERAL,
    E_V_EPS,
)


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def contact_force(env, x0, x1, x2, v0, v1, v2):
    """Reaction force on the end-effector and normal-force magnitude."""
    model = env[E_MODEL]
    if model == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    n0 = env[E_NORMAL]
    n1 = env[E_NORMAL + 1]
    n2 = env[E_NORMAL + 2]
    delta = (n0 * (env[E_POINT] - x0) + n1 * (env[E_POINT + 1] - x1)
             + n2 * (env[E_POINT + 2] - x2))
    if delta < 0.0:
        return 0.0, 0.0, 0.0, 0.0
    vn = n0 * v0 + n1 * v1 + n2 * v2
    delta_dot = -vn
    if model == 1.0:  # Kelvin-Voigt (3.3)
        fn = env[E_STIFFNESS] * delta + env[E_DAMPING] * delta_dot
    else:  # Hunt-Crossley (3.4)
        de = delta ** env[E_EXPONENT]
        fn = env[E_STIFFNESS] * de + env[E_DAMPING] * de * delta_dot
    if env[E_UNILATERAL] != 0.0 and fn < 0.0:
        fn = 0.0
    f0 = fn * n0
    f1 = fn * n1
    f2 = fn * n2
    mu = env[E_MU]
    if mu > 0.0:
        t0 = v0 - vn * n0
        t1 = v1 - vn * n1
        t2 = v2 - vn * n2
        c = mu * fn / math.sqrt(t0 * t0 + t1 * t1 + t2 * t2 + env[E_V_EPS] * env[E_V_EPS])
        f0 -= c * t0
        f1 -= c * t1
        f2 -= c * t2
    return f0, f1, f2, fn
