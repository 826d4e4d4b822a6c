"""Compiled (numba) contact-force kernel; the plain version is
:meth:`impedance_pbd.contact.Environment.force_on_robot` (tested against it).

``contact_force(env, x0, x1, x2, v0, v1, v2) -> (f0, f1, f2, fn)``: force on the
robot ``f_ext`` (N) and normal-force magnitude ``fn >= 0`` (unilateral law) for
the parameter layout of :data:`impedance_pbd.contact._models.ENV_NPARAM`.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, fastmath=False, error_model="numpy", inline="always")
def contact_force(env, x0, x1, x2, v0, v1, v2):
    """Reaction force on the end-effector and normal-force magnitude."""
    model = env[0]
    if model == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    n0 = env[8]
    n1 = env[9]
    n2 = env[10]
    delta = n0 * (env[5] - x0) + n1 * (env[6] - x1) + n2 * (env[7] - x2)
    if delta < 0.0:
        return 0.0, 0.0, 0.0, 0.0
    vn = n0 * v0 + n1 * v1 + n2 * v2
    delta_dot = -vn
    if model == 1.0:  # Kelvin-Voigt (3.3)
        fn = env[1] * delta + env[2] * delta_dot
    else:  # Hunt-Crossley (3.4)
        de = delta ** env[3]
        fn = env[1] * de + env[2] * de * delta_dot
    if env[4] != 0.0 and fn < 0.0:
        fn = 0.0
    f0 = fn * n0
    f1 = fn * n1
    f2 = fn * n2
    mu = env[11]
    if mu > 0.0:
        t0 = v0 - vn * n0
        t1 = v1 - vn * n1
        t2 = v2 - vn * n2
        c = mu * fn / math.sqrt(t0 * t0 + t1 * t1 + t2 * t2 + env[12] * env[12])
        f0 -= c * t0
        f1 -= c * t1
        f2 -= c * t2
    return f0, f1, f2, fn
