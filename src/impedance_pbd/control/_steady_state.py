"""Closed-form steady state of Cartesian impedance control against a plane (4.33)-(4.51).

The environment is the bilateral spring (4.31)-(4.32): the reaction on the
robot is ``f_ext = -k_E n n^T (x - x_E)``.  Under the thesis's assumptions
(``J(q_eq) ~ J(theta_eq)``, ``x(q_eq) ~ x(theta_eq)``, ``g(q_eq) ~
gbar(theta_eq)``; docs/theory.md §4.5) the static balance is (4.38)::

    delta_eq = k_E n n^T (x_E - x_eq) - K_x (x_eq - x_ref)

with ``delta_eq`` the Cartesian image of the remaining static motor
friction.  The functions below solve it for ``x_eq`` and return the force
the robot exerts on the environment, ``f_eq = k_E n n^T (x_eq - x_E)``
(4.39).  The formulas hold while the tip is in contact (for an outward
normal n: ``n . (x_eq - x_E) <= 0``); the spring model gives a pulling force
otherwise.  The sign of ``n`` does not matter here (only ``n n^T`` enters).
"""

from __future__ import annotations

from typing import overload

import numpy as np
from numpy.typing import ArrayLike

from impedance_pbd._geometry import positive_stiffness, unit_vectors, vectors3
from impedance_pbd.errors import InputError

__all__ = ["apparent_stiffness", "steady_state_directional", "steady_state_isotropic"]


@overload
def apparent_stiffness(k_E: float, k: float) -> float: ...
@overload
def apparent_stiffness(k_E: ArrayLike, k: ArrayLike) -> float | np.ndarray: ...
def apparent_stiffness(k_E: ArrayLike, k: ArrayLike) -> float | np.ndarray:
    """Series stiffness of environment and controller, ``k_E k / (k_E + k)``.

    The equivalent stiffness of (4.45)/(4.51): about ``k`` if ``k_E >> k``
    and about ``k_E`` if ``k >> k_E``.  Either argument may be ``inf``
    (rigid), giving the other.

    Parameters
    ----------
    k_E, k : float or array_like
        Positive stiffnesses, N/m (broadcast together).

    Returns
    -------
    float or ndarray
        N/m.
    """
    k_E = positive_stiffness(k_E, "k_E", allow_inf=True)
    k = positive_stiffness(k, "k", allow_inf=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = 1.0 / (1.0 / k_E + 1.0 / k)
    return out if out.ndim else float(out)


def steady_state_isotropic(x_ref: ArrayLike, x_E: ArrayLike, normal: ArrayLike, k_E: ArrayLike,
                           k_x: ArrayLike, delta: ArrayLike | None = None
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Equilibrium for the isotropic stiffness ``K_x = k_x I``, (4.40)-(4.45).

    ::

        x_eq = n n^T [k_x/(k_E+k_x) (x_ref - delta/k_x) + k_E/(k_E+k_x) x_E]
               + (I - n n^T)(x_ref - delta/k_x)                          (4.44)
        f_eq = k_E k_x/(k_E+k_x) n n^T (x_ref - delta/k_x - x_E)           (4.45)

    Parameters
    ----------
    x_ref : array_like, shape (..., 3)
        Cartesian setpoint, m.
    x_E : array_like, shape (..., 3)
        Restitution point of the surface, m.
    normal : array_like, shape (..., 3)
        Surface normal (either sign; normalised here).
    k_E : float or array_like, shape (...)
        Environment stiffness, N/m (``inf`` for a rigid surface).
    k_x : float or array_like, shape (...)
        Controller stiffness, N/m.
    delta : array_like, shape (..., 3), optional
        Friction term ``delta_eq`` of (4.38), N; zero if omitted.

    Returns
    -------
    x_eq : ndarray, shape (..., 3)
        Equilibrium tip position, m.
    f_eq : ndarray, shape (..., 3)
        Force the robot exerts on the environment (4.39), N.
    """
    k_x = positive_stiffness(k_x, "k_x", allow_inf=False)
    return steady_state_directional(x_ref, x_E, normal, k_E, k_x, k_x, delta)


def steady_state_directional(x_ref: ArrayLike, x_E: ArrayLike, normal: ArrayLike, k_E: ArrayLike,
                             k_f: ArrayLike, k_p: ArrayLike, delta: ArrayLike | None = None
                             ) -> tuple[np.ndarray, np.ndarray]:
    """Equilibrium for ``K_x = k_f n n^T + k_p (I - n n^T)``, (4.46)-(4.51).

    ::

        x_eq = n n^T [k_f/(k_E+k_f) (x_ref - delta/k_f) + k_E/(k_E+k_f) x_E]
               + (I - n n^T)(x_ref - delta/k_p)                          (4.50)
        f_eq = k_E k_f/(k_E+k_f) n n^T (x_ref - delta/k_f - x_E)           (4.51)

    (4.47) is used with ``x_E`` in its last term: the printed ``delta_eq``
    there contradicts the direct solution of (4.46) (docs/theory.md §4.5;
    the tests show the printed form violating the force balance).

    Parameters
    ----------
    x_ref : array_like, shape (..., 3)
        Cartesian setpoint, m.
    x_E : array_like, shape (..., 3)
        Restitution point of the surface, m.
    normal : array_like, shape (..., 3)
        Surface normal (either sign; normalised here).
    k_E : float or array_like, shape (...)
        Environment stiffness, N/m (``inf`` for a rigid surface).
    k_f : float or array_like, shape (...)
        Controller stiffness along the normal (force-controlled), N/m.
    k_p : float or array_like, shape (...)
        Controller stiffness in the tangent plane (position-controlled), N/m.
    delta : array_like, shape (..., 3), optional
        Friction term ``delta_eq`` of (4.38), N; zero if omitted.

    Returns
    -------
    x_eq : ndarray, shape (..., 3)
        Equilibrium tip position, m.
    f_eq : ndarray, shape (..., 3)
        Force the robot exerts on the environment (4.39), N.
    """
    x_ref = vectors3(x_ref, "x_ref")
    x_E = vectors3(x_E, "x_E")
    n = unit_vectors(normal)
    delta = np.zeros(3) if delta is None else vectors3(delta, "delta")
    k_E = positive_stiffness(k_E, "k_E", allow_inf=True)
    k_f = positive_stiffness(k_f, "k_f", allow_inf=False)
    k_p = positive_stiffness(k_p, "k_p", allow_inf=False)
    try:
        lead = np.broadcast_shapes(x_ref.shape[:-1], x_E.shape[:-1], n.shape[:-1],
                                   delta.shape[:-1], k_E.shape, k_f.shape, k_p.shape)
    except ValueError:
        raise InputError("steady state: input shapes do not broadcast: x_ref "
                         f"{x_ref.shape}, x_E {x_E.shape}, normal {n.shape}, delta "
                         f"{delta.shape}, k_E {k_E.shape}, k_f {k_f.shape}, "
                         f"k_p {k_p.shape}") from None
    k_E, k_f, k_p = k_E[..., None], k_f[..., None], k_p[..., None]

    def normal_part(v):  # n n^T v
        return np.sum(v * n, axis=-1, keepdims=True) * n

    shifted_n = x_ref - delta / k_f  # x_ref - delta/k_f
    shifted_t = x_ref - delta / k_p  # x_ref - delta/k_p
    rigid = np.isposinf(k_E)
    with np.errstate(invalid="ignore", divide="ignore"):
        w_ref = np.where(rigid, 0.0, k_f / (k_E + k_f))  # k_f/(k_E+k_f)
        w_E = np.where(rigid, 1.0, k_E / (k_E + k_f))  # k_E/(k_E+k_f)
    x_eq = (normal_part(w_ref * shifted_n + w_E * x_E)
            + shifted_t - normal_part(shifted_t))  # (4.50)
    k_app = 1.0 / (1.0 / k_E + 1.0 / k_f)  # k_E k_f/(k_E+k_f)
    f_eq = k_app * normal_part(shifted_n - x_E)  # (4.51)
    shape = lead + (3,)
    return np.broadcast_to(x_eq, shape).copy(), np.broadcast_to(f_eq, shape).copy()
