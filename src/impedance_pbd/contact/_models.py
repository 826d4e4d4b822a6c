"""Environment models: a planar surface with a normal-force law and friction.

Sign conventions (docs/theory.md §0 and (4.31)):

* The plane is given by a point ``p`` on it and its *outward* normal ``n``
  (unit, pointing out of the environment into free space).  The environment
  occupies ``n . (x - p) < 0``.
* The penetration is ``delta = n . (p - x)`` (m, positive inside) and its rate
  ``delta_dot = -n . xdot`` (m/s).
* :func:`force_on_robot` returns the reaction ``f_ext`` on the end-effector,
  the force entering (4.4) through ``J^T``; the identification uses the force
  *on the environment*, ``f = -f_ext`` (:func:`force_on_environment`).  For the
  plane of (4.31)-(4.32), ``f_ext = -k_E n n^T (x - x_E) = k_E delta n``.

Normal-force laws (penetration ``delta >= 0``; zero outside):

* Kelvin-Voigt (3.3): ``f_n = k delta + b delta_dot``.
* Hunt-Crossley (3.4): ``f_n = k delta^e + b delta^e delta_dot`` (``e`` is the
  thesis's ``n``; the spring is nonlinear for ``e != 1``, docs/theory.md §1.2).

As printed, both laws can *pull* (``f_n < 0``) when the tip leaves the surface
faster than ``k delta / b``; a real surface cannot, so the default is the
unilateral ``max(0, f_n)`` (docs/theory.md §1.1 allows it; ``unilateral=False`` gives
the printed law).

Friction along the surface (not in the thesis's simulations, off by default) is
a regularised Coulomb law on the robot,
``f_t = -mu f_n v_t / sqrt(|v_t|^2 + v_eps^2)``, with ``v_t = (I - n n^T) xdot``
the sliding velocity; it always opposes sliding and is bounded by ``mu f_n``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd._flat import FlatLayout
from impedance_pbd.defaults import ENV_DAMPING, ENV_STIFFNESS
from impedance_pbd.errors import InputError

__all__ = [
    "Plane",
    "KelvinVoigt",
    "HuntCrossley",
    "CoulombFriction",
    "Environment",
    "NO_CONTACT",
    "KELVIN_VOIGT",
    "HUNT_CROSSLEY",
    "ENV",
    "ENV_NPARAM",
]

# Normal-force model ids used in the compiled kernels.
NO_CONTACT = 0
KELVIN_VOIGT = 1
HUNT_CROSSLEY = 2

# Kernel parameter layout (float64 vector), packed by :meth:`Environment.kernel_params`
# and read by name in ``contact/_kernels.py``.
ENV = FlatLayout("environment", (
    ("model", 1, "contact law id (0 none, KELVIN_VOIGT, HUNT_CROSSLEY)"),
    ("stiffness", 1, "k of (3.3)/(3.4), N/m (N/m^exponent)"),
    ("damping", 1, "b of (3.3)/(3.4), N s/m (N s/m^(exponent+1))"),
    ("exponent", 1, "Hunt-Crossley exponent of (3.4)"),
    ("unilateral", 1, "normal force clipped at 0 (0/1)"),
    ("point", 3, "a point p of the surface, m"),
    ("normal", 3, "outward unit normal n"),
    ("mu", 1, "friction coefficient mu"),
    ("v_eps", 1, "friction regularisation velocity, m/s"),
))
ENV_NPARAM = ENV.size
(E_MODEL, E_STIFFNESS, E_DAMPING, E_EXPONENT, E_UNILATERAL, E_POINT, E_NORMAL, E_MU,
 E_V_EPS) = ENV.offsets(*(f.name for f in ENV.fields))


def _finite_nonneg(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise InputError(f"{name}: expected a finite number >= 0, got {value!r}")
    return v


@dataclass(frozen=True)
class Plane:
    """A plane given by a point and its outward unit normal.

    Attributes
    ----------
    point : array, shape (3,)
        A point on the surface (the point of restitution ``x_E``), m.
    normal : array, shape (3,)
        Outward normal (normalised on construction), dimensionless.
    """

    point: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.49497, 0.0]))
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))

    def __post_init__(self) -> None:
        p = np.asarray(self.point, dtype=np.float64).reshape(-1)
        n = np.asarray(self.normal, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError(f"plane point: expected 3 finite numbers, got {self.point!r}")
        if n.shape != (3,) or not np.all(np.isfinite(n)):
            raise InputError(f"plane normal: expected 3 finite numbers, got {self.normal!r}")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise InputError(f"plane normal: expected a non-zero vector, got {self.normal!r}")
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "normal", n / norm)

    def penetration(self, x: np.ndarray) -> np.ndarray:
        """Penetration depth ``delta = n . (p - x)``.

        Parameters
        ----------
        x : array, shape (3,) or (n_samples, 3)
            End-effector position, m.

        Returns
        -------
        delta : float or array, shape (n_samples,)
            Positive inside the environment, m.
        """
        return (self.point - np.asarray(x, dtype=np.float64)) @ self.normal

    def projector(self) -> np.ndarray:
        """``n n^T`` (3, 3): projection on the constrained direction (4.32)."""
        return np.outer(self.normal, self.normal)


@dataclass(frozen=True)
class KelvinVoigt:
    """Linear spring-damper normal force (3.3)."""

    stiffness: float = ENV_STIFFNESS  # N/m, k_E
    damping: float = ENV_DAMPING  # N s/m, b_E
    unilateral: bool = True  # clamp at 0 (never pulls); False = (3.3) as printed

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", _finite_nonneg("stiffness", self.stiffness))
        object.__setattr__(self, "damping", _finite_nonneg("damping", self.damping))

    model_id = KELVIN_VOIGT
    exponent = 1.0

    def normal_force(self, delta: float | np.ndarray,
                     delta_dot: float | np.ndarray) -> np.ndarray:
        """Normal force magnitude, N, for penetration ``delta`` (m) and rate (m/s)."""
        delta = np.asarray(delta, dtype=np.float64)
        f = self.stiffness * delta + self.damping * np.asarray(delta_dot, dtype=np.float64)
        if self.unilateral:
            f = np.maximum(f, 0.0)
        return np.where(delta >= 0.0, f, 0.0)


@dataclass(frozen=True)
class HuntCrossley:
    """Hunt-Crossley normal force (3.4): ``k d^e + b d^e d_dot``."""

    stiffness: float = ENV_STIFFNESS  # N/m^e
    damping: float = ENV_DAMPING  # N s/m^(e+1)
    exponent: float = 1.5  # dimensionless, the thesis's n
    unilateral: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", _finite_nonneg("stiffness", self.stiffness))
        object.__setattr__(self, "damping", _finite_nonneg("damping", self.damping))
        e = float(self.exponent)
        if not math.isfinite(e) or e <= 0.0:
            raise InputError(f"exponent: expected a finite number > 0, got {self.exponent!r}")
        object.__setattr__(self, "exponent", e)

    model_id = HUNT_CROSSLEY

    def normal_force(self, delta: float | np.ndarray,
                     delta_dot: float | np.ndarray) -> np.ndarray:
        """Normal force magnitude, N (see :class:`KelvinVoigt`)."""
        delta = np.asarray(delta, dtype=np.float64)
        de = np.where(delta > 0.0, np.abs(delta), 0.0) ** self.exponent
        f = self.stiffness * de + self.damping * de * np.asarray(delta_dot, dtype=np.float64)
        if self.unilateral:
            f = np.maximum(f, 0.0)
        return np.where(delta >= 0.0, f, 0.0)


@dataclass(frozen=True)
class CoulombFriction:
    """Regularised Coulomb friction along the surface."""

    coefficient: float = 0.0  # mu, dimensionless
    regularization_velocity: float = 1e-3  # m/s, v_eps (smooth sign)

    def __post_init__(self) -> None:
        object.__setattr__(self, "coefficient",
                           _finite_nonneg("friction coefficient", self.coefficient))
        v = float(self.regularization_velocity)
        if not math.isfinite(v) or v <= 0.0:
            raise InputError(
                f"friction regularization velocity: expected a number > 0, got {v!r}")
        object.__setattr__(self, "regularization_velocity", v)


@dataclass(frozen=True)
class Environment:
    """A planar environment: surface, normal-force law, friction.

    ``law = None`` means free space (no contact at all).
    """

    plane: Plane = field(default_factory=Plane)
    law: KelvinVoigt | HuntCrossley | None = field(default_factory=KelvinVoigt)
    friction: CoulombFriction = field(default_factory=CoulombFriction)

    def force_on_robot(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """Reaction force on the end-effector ``f_ext`` (4.31), N.

        Parameters
        ----------
        x, xd : array, shape (3,) or (n_samples, 3)
            End-effector position (m) and velocity (m/s).

        Returns
        -------
        f_ext : array, same shape as ``x``
            Normal push ``f_n n`` plus friction along the surface, N.
        """
        x = np.asarray(x, dtype=np.float64)
        xd = np.asarray(xd, dtype=np.float64)
        shape = x.shape
        x2 = x.reshape(-1, 3)
        xd2 = xd.reshape(-1, 3)
        if self.law is None:
            return np.zeros(shape)
        n = self.plane.normal
        fn = self.law.normal_force((self.plane.point - x2) @ n, -(xd2 @ n))
        f = fn[:, None] * n
        mu = self.friction.coefficient
        if mu > 0.0:
            vt = xd2 - (xd2 @ n)[:, None] * n
            speed = np.sqrt(np.sum(vt * vt, axis=1) + self.friction.regularization_velocity**2)
            f = f - (mu * fn / speed)[:, None] * vt
        return f.reshape(shape)

    def force_on_environment(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """Force the end-effector applies to the environment, ``f = -f_ext``, N."""
        return -self.force_on_robot(x, xd)

    def normal_force(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """Normal force magnitude ``f_n >= 0`` (unilateral law), N."""
        if self.law is None:
            return np.zeros(np.shape(x)[:-1])
        n = self.plane.normal
        return self.law.normal_force((self.plane.point - np.asarray(x)) @ n,
                                     -(np.asarray(xd) @ n))

    def kernel_params(self) -> np.ndarray:
        """Flat float64 parameters (:data:`ENV`) for the compiled kernel."""
        law = self.law
        return ENV.pack(
            model=0.0 if law is None else law.model_id,
            stiffness=0.0 if law is None else law.stiffness,
            damping=0.0 if law is None else law.damping,
            exponent=0.0 if law is None else law.exponent,
            unilateral=1.0 if law is not None and law.unilateral else 0.0,
            point=self.plane.point, normal=self.plane.normal,
            mu=self.friction.coefficient, v_eps=self.friction.regularization_velocity)
