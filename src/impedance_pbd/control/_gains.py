"""Controller configuration: gain sets, transition settings, the controller.

The flat float64 layouts used by the compiled kernels (``GAIN``, ``CTRL``)
are tables of named fields in :mod:`impedance_pbd.control._layouts`; the
packers here fill them by name.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd import defaults as D
from impedance_pbd._geometry import AXIS_NAMES, directional_matrix, psd_matrix
from impedance_pbd.control._layouts import CTRL, CTRL_NPARAM, GAIN, GAIN_NPARAM
from impedance_pbd.errors import InputError

__all__ = [
    "ImpedanceGains",
    "Transition",
    "ControllerConfig",
    "LAWS",
    "GRAVITY_MODES",
    "SOLVERS",
    "ERROR_MODES",
    "AXES",
    "axis_mask",
    "normal_tangential_stiffness",
    "GAIN_NPARAM",
    "CTRL_NPARAM",
]

# Control laws (kernel ids).
LAWS = {"joint": 0, "cartesian": 1, "joint-approximation": 2, "gravity": 3}
# Gravity compensation: none, plain g(theta) (the thesis's experiments),
# motor-side g(q_bar(theta)) by the fixed-point iteration (5.10)-(5.11).
GRAVITY_MODES = {"none": 0, "plain": 1, "motor": 2}
# Where the Cartesian error is evaluated (docs/theory.md §4.3):
#   "motor"       Lambda(theta), J(theta)               (4.24) as printed
#   "link"        Lambda(q_bar(theta)), exact gradient  J_bar = J(q_bar) dq_bar/dtheta (default)
#   "link-plain"  Lambda(q_bar(theta)), J(q_bar)        (approximate gradient)
ERROR_MODES = {"motor": 0, "link": 1, "link-plain": 2}
AXES = tuple(AXIS_NAMES)  # ("x", "y", "z")

SOLVERS = {"fixed-point": 0, "newton": 1}


def axis_mask(axes: Iterable[str]) -> np.ndarray:
    """Selection matrix ``P = diag(mask)`` (3, 3) of the controlled Cartesian axes."""
    axes = tuple(axes)
    bad = [a for a in axes if a not in AXES]
    if bad or len(set(axes)) != len(axes) or not axes:
        raise InputError(f"axes: expected distinct names from {list(AXES)}, got {list(axes)}")
    return np.diag([1.0 if a in axes else 0.0 for a in AXES])


def normal_tangential_stiffness(normal: np.ndarray, k_normal: float,
                                k_tangential: float) -> np.ndarray:
    """``K_x = k_f n n^T + k_p (I - n n^T)`` (thesis case B before (4.46)).

    Parameters
    ----------
    normal : array, shape (3,)
        Contact normal (normalised here).
    k_normal, k_tangential : float
        Stiffness (or damping) along the normal and along the surface.

    Returns
    -------
    K : array, shape (3, 3)
    """
    return directional_matrix(normal, k_normal, k_tangential)  # the one home of (F.3)


@dataclass(frozen=True)
class ImpedanceGains:
    """One gain set of the impedance controllers.

    Only the fields the chosen law uses matter: ``joint`` uses K_theta, D_theta;
    ``cartesian`` K_x, D_x; ``joint-approximation`` (4.30) K_x and D_theta.
    Every law uses ``inertia_scaling`` (4.9), ``0 < B_theta <= B``.
    Matrices accept a scalar, a diagonal or a full matrix on construction.
    """

    stiffness_x: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # N/m, K_x
    damping_x: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # N s/m, D_x
    stiffness_theta: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))  # N m/rad
    damping_theta: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))  # N m s/rad
    inertia_scaling: np.ndarray = field(
        default_factory=lambda: np.array([0.1592, 0.1592]))  # kg m^2, B_theta

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness_x", psd_matrix("stiffness_x", self.stiffness_x, 3))
        object.__setattr__(self, "damping_x", psd_matrix("damping_x", self.damping_x, 3))
        object.__setattr__(self, "stiffness_theta",
                           psd_matrix("stiffness_theta", self.stiffness_theta, 2))
        object.__setattr__(self, "damping_theta",
                           psd_matrix("damping_theta", self.damping_theta, 2))
        b = np.asarray(self.inertia_scaling, dtype=np.float64)
        if b.ndim == 0:
            b = np.full(2, float(b))
        if b.shape != (2,) or not np.all(np.isfinite(b)) or np.any(b <= 0.0):
            raise InputError(f"inertia_scaling: expected 2 numbers > 0, got "
                             f"{self.inertia_scaling!r}")
        object.__setattr__(self, "inertia_scaling", b)

    def masked(self, axes: Iterable[str]) -> ImpedanceGains:
        """The same gains with K_x, D_x restricted to the controlled ``axes`` (P K P)."""
        P = axis_mask(axes)
        return ImpedanceGains(P @ self.stiffness_x @ P, P @ self.damping_x @ P,
                              self.stiffness_theta, self.damping_theta, self.inertia_scaling)

    def flat(self) -> np.ndarray:
        """The kernel layout :data:`~impedance_pbd.control._layouts.GAIN` (GAIN_NPARAM,)."""
        return GAIN.pack(K_x=self.stiffness_x, D_x=self.damping_x,
                         K_theta=self.stiffness_theta, D_theta=self.damping_theta,
                         B_theta=self.inertia_scaling)

    @staticmethod
    def from_flat(v: np.ndarray) -> ImpedanceGains:
        """Inverse of :meth:`flat`."""
        f = GAIN.unpack(v)
        return ImpedanceGains(f["K_x"].reshape(3, 3), f["D_x"].reshape(3, 3),
                              f["K_theta"].reshape(2, 2), f["D_theta"].reshape(2, 2),
                              f["B_theta"])


@dataclass(frozen=True)
class Transition:
    """Contact-transition control (docs/theory.md §4.6): force hysteresis and gain filter (5.1).

    ``Q`` switches 0 -> 1 when the normal contact force exceeds ``force_high``
    (strict) and 1 -> 0 when it falls to ``force_low`` or below (non-strict,
    docs/theory.md §4.6: with ``force_low = 0`` a strict test never fires).
    """

    force_high: float = D.HYSTERESIS_HIGH  # N, f_thres,high
    force_low: float = 0.0  # N, f_thres,low
    omega_n: float = 30.0  # rad/s, (5.1)
    zeta: float = 1.0  # damping ratio of (5.1)

    def __post_init__(self) -> None:
        for name in ("force_high", "force_low", "omega_n", "zeta"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0.0:
                raise InputError(f"{name}: expected a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        if self.omega_n <= 0.0 or self.zeta <= 0.0:
            raise InputError(f"omega_n, zeta: expected numbers > 0, got {self.omega_n!r}, "
                             f"{self.zeta!r}")
        if self.force_low > self.force_high:
            raise InputError(f"force_low: expected <= force_high ({self.force_high}), "
                             f"got {self.force_low}")


@dataclass(frozen=True)
class ControllerConfig:
    """A passivity-based impedance controller (docs/theory.md §4).

    Attributes
    ----------
    law : str
        ``"joint"`` (4.9)-(4.10), ``"cartesian"`` (4.23)-(4.24),
        ``"joint-approximation"`` (4.30) or ``"gravity"`` (zero-gravity mode:
        ``u = g_bar(theta)`` only, used for hand guiding).
    gravity : str
        ``"motor"``: ``g(q_bar(theta))`` by ``gravity_iterations`` fixed-point
        steps (5.10)-(5.11); ``"plain"``: ``g(theta)``; ``"none"``.
    gravity_iterations : int
        n of (5.11), 5 in the thesis (Newton steps for ``gravity_solver="newton"``).
    gravity_solver : str
        ``"fixed-point"`` (5.10)-(5.11), the thesis's; ``"newton"``: Newton steps
        on ``q + K^-1 g(q) = theta`` from ``theta``, which reach the same
        ``q_bar(theta)`` to machine precision in 2 steps on both arms (about
        30 % faster simulations; an option, not the thesis).
    error_at : str
        ``"link"`` (default), ``"link-plain"`` or ``"motor"``, see :data:`ERROR_MODES`.
    axes : tuple of str
        Controlled Cartesian axes (K_x, D_x act on these only).
    free : ImpedanceGains
        Gains of free motion (the only set without ``transition``).
    constrained : ImpedanceGains or None
        Gains of constrained motion, selected by the hysteresis.
    transition : Transition or None
        Hysteresis and gain smoothing; requires ``constrained``.
    timing : str
        ``"continuous"`` (evaluated at every integrator stage, as the thesis's
        Simulink model) or ``"sampled"`` (zero-order hold at ``sample_time``).
    sample_time : float
        Controller period of the sampled controller, s.
    """

    law: str = "cartesian"
    gravity: str = "motor"
    gravity_iterations: int = D.GRAVITY_ITERATIONS
    gravity_solver: str = "fixed-point"
    error_at: str = "link"
    axes: tuple[str, ...] = AXES
    free: ImpedanceGains = field(default_factory=ImpedanceGains)
    constrained: ImpedanceGains | None = None
    transition: Transition | None = None
    timing: str = "continuous"
    sample_time: float = D.SAMPLE_TIME  # s

    def __post_init__(self) -> None:
        for name, table in (("law", LAWS), ("gravity", GRAVITY_MODES),
                            ("error_at", ERROR_MODES), ("gravity_solver", SOLVERS),
                            ("timing", {"continuous": 0, "sampled": 1})):
            if getattr(self, name) not in table:
                raise InputError(f"controller {name}: expected one of {sorted(table)}, "
                                 f"got {getattr(self, name)!r}")
        it = self.gravity_iterations
        if isinstance(it, bool) or not isinstance(it, int | np.integer) or it < 0:
            raise InputError(f"gravity_iterations: expected an integer >= 0, got {it!r}")
        object.__setattr__(self, "axes", tuple(self.axes))
        axis_mask(self.axes)
        if (self.transition is None) != (self.constrained is None):
            raise InputError("controller: 'constrained' gains and 'transition' go together; "
                             "got only one of them")
        ts = float(self.sample_time)
        if not math.isfinite(ts) or ts <= 0.0:
            raise InputError(f"sample_time: expected a number > 0, got {self.sample_time!r}")

    def gain_sets(self) -> tuple[ImpedanceGains, ImpedanceGains]:
        """(free, constrained) gains, masked to the controlled axes."""
        free = self.free.masked(self.axes)
        con = self.constrained.masked(self.axes) if self.constrained is not None else free
        return free, con

    def kernel_params(self, time_step: float, initial_q: float = 0.0) -> np.ndarray:
        """Flat controller parameters :data:`~impedance_pbd.control._layouts.CTRL`
        (CTRL_NPARAM,) for integration step ``time_step``."""
        ratio = 1
        if self.timing == "sampled":
            r = self.sample_time / time_step
            ratio = int(round(r))
            if ratio < 1 or abs(r - ratio) > 1e-9 * r:
                raise InputError(f"sample_time: expected an integer multiple of the time step "
                                 f"{time_step}, got {self.sample_time}")
        tr = self.transition
        return CTRL.pack(
            law=LAWS[self.law], gravity=GRAVITY_MODES[self.gravity],
            iterations=self.gravity_iterations, error_at=ERROR_MODES[self.error_at],
            transition=0.0 if tr is None else 1.0, initial_q=initial_q,
            sampled=1.0 if self.timing == "sampled" else 0.0, ratio=ratio,
            force_high=tr.force_high if tr else 0.0, force_low=tr.force_low if tr else 0.0,
            omega_n=tr.omega_n if tr else 1.0, zeta=tr.zeta if tr else 1.0,
            solver=SOLVERS[self.gravity_solver])
