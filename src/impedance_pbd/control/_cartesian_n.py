"""Cartesian impedance for n-joint flexible-joint arms (docs/theory.md §4.8).

The law of (4.23)-(4.24) with joint-torque feedback (4.9), generalised from the
thesis's two joints to an n-joint :class:`impedance_pbd.robots.UrdfArm` and
extended to 6-D (Ott 2008; Albu-Schäffer, Ott, Hirzinger 2007):

* static link position ``q_bar(theta)``: the root of ``q + K^{-1} g(q) = theta``
  by the fixed-point iteration (5.10)-(5.11), run to convergence;
* the task error is evaluated at ``q_bar(theta)``; its exact gradient is
  ``J_bar = J(q_bar) A^{-1}``, ``A = I + K^{-1} dg/dq(q_bar)`` (6 x n);
* translation: ``F = -K_x (x - x_ref) - D_x (J_bar_v thetad - xd_ref)`` (N);
* rotation: with the unit quaternion ``(eta, eps)`` of ``R_ref^T R`` the
  potential ``V_o = 2 eps^T K_o eps`` (``K_o`` in the end-effector frame,
  N m/rad; for ``K_o = k I`` it is ``2 k sin^2(phi/2) = k (1 - cos phi)``, phi
  the rotation angle) has the moment
  ``m = -R 2 (eta I - S(eps)) K_o eps - D_o omega`` in the base axes, the
  quaternion-based error of Caccavale, Natale et al. 1999 and Ott 2008 (exact
  gradient, so the law stays passive);
* null space (redundant arms, n > 6): ``tau_n = P (-K_n (theta - theta_n) -
  D_n P thetad)`` with the projector ``P = I - J_bar^T (J_bar J_bar^T)^{-1}
  J_bar``: ``(J_bar J_bar^T)^{-1} J_bar tau_n = 0`` (no task-space force), the
  damping part is passive (``P D_n P`` is positive semi-definite), the projected
  stiffness is not a gradient in general (Albu-Schäffer et al. 2007) and is off
  by default;
* ``u = J_bar^T [F; m] + g(q_bar) + tau_n``, and the torque-feedback inner law
  ``tau_m = B B_th^{-1} u + (I - B B_th^{-1}) tau``.

Zero-gravity mode (the demonstration) is ``u = g(q_bar)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from impedance_pbd.errors import InputError

if TYPE_CHECKING:
    from impedance_pbd.robots._urdf import UrdfArm

__all__ = ["CartesianGainsN", "static_link_position_n", "link_side_pose_n",
           "quaternion_error", "task_potential_n", "cartesian_input_n", "motor_torque_n"]


def _mat3(name: str, value) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = float(a) * np.eye(3)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected a number or a finite 3x3 matrix, got {value!r}")
    if not np.allclose(a, a.T, atol=1e-9 * max(1.0, np.abs(a).max())):
        raise InputError(f"{name}: expected a symmetric matrix")
    if np.linalg.eigvalsh(0.5 * (a + a.T)).min() < -1e-9 * max(1.0, np.abs(a).max()):
        raise InputError(f"{name}: expected a positive semi-definite matrix")
    return a


@dataclass(frozen=True)
class CartesianGainsN:
    """Gains of the n-joint Cartesian impedance law.

    Parameters
    ----------
    stiffness : array_like, shape (3, 3) or scalar
        Translational stiffness K_x, N/m.
    damping : array_like, shape (3, 3) or scalar
        Translational damping D_x, N s/m.
    rotational_stiffness : array_like, shape (3, 3) or scalar
        K_o in the end-effector frame, N m/rad (0: orientation free).
    rotational_damping : array_like, shape (3, 3) or scalar
        D_o on the angular velocity (base axes), N m s/rad.
    nullspace_stiffness : array_like, shape (n,) or scalar
        K_n, N m/rad (0 by default).
    nullspace_damping : array_like, shape (n,) or scalar
        D_n, N m s/rad.
    inertia_scaling : array_like, shape (n,), optional
        B_theta of (4.9), kg m^2, ``0 < B_theta <= B``; None: B (no scaling).
    """

    stiffness: np.ndarray = field(default_factory=lambda: 2000.0 * np.eye(3))
    damping: np.ndarray = field(default_factory=lambda: 60.0 * np.eye(3))
    rotational_stiffness: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    rotational_damping: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    nullspace_stiffness: np.ndarray | float = 0.0
    nullspace_damping: np.ndarray | float = 0.0
    inertia_scaling: np.ndarray | None = None

    def __post_init__(self) -> None:
        for k in ("stiffness", "damping", "rotational_stiffness", "rotational_damping"):
            object.__setattr__(self, k, _mat3(k, getattr(self, k)))
        for k in ("nullspace_stiffness", "nullspace_damping"):
            a = np.asarray(getattr(self, k), dtype=np.float64)
            if np.any(~np.isfinite(a)) or np.any(a < 0):
                raise InputError(f"{k}: expected finite numbers >= 0")
            object.__setattr__(self, k, a)
        object.__setattr__(self, "_orientation", bool(
            np.any(self.rotational_stiffness) or np.any(self.rotational_damping)))
        object.__setattr__(self, "_nullspace", bool(
            np.any(self.nullspace_stiffness) or np.any(self.nullspace_damping)))
        object.__setattr__(self, "_null_k", bool(np.any(self.nullspace_stiffness)))

    if TYPE_CHECKING:  # set in __post_init__, not dataclass fields
        _orientation: bool = field(init=False, repr=False)
        _nullspace: bool = field(init=False, repr=False)
        _null_k: bool = field(init=False, repr=False)

    @property
    def orientation(self) -> bool:
        """True when the orientation is controlled (any rotational gain non-zero)."""
        return self._orientation

    @property
    def nullspace(self) -> bool:
        """True when a null-space term is active."""
        return self._nullspace

    def scaling_for(self, arm: UrdfArm) -> np.ndarray:
        """B_theta for ``arm`` (n,), checked ``0 < B_theta <= B``, kg m^2."""
        B = arm.rotor_inertia
        if self.inertia_scaling is None:
            return B.copy()
        bt = np.asarray(self.inertia_scaling, dtype=np.float64) * np.ones(arm.dof)
        if np.any(bt <= 0) or np.any(bt > B * (1 + 1e-12)):
            raise InputError(f"inertia_scaling: expected 0 < B_theta <= B = {B.tolist()}")
        return bt


def static_link_position_n(arm: UrdfArm, theta: np.ndarray, iterations: int | None = None,
                           tol: float = 1e-14, max_iterations: int = 100) -> np.ndarray:
    """``q_bar(theta)``: the root of ``q + K^{-1} g(q) = theta`` (5.10)-(5.11), rad.

    Parameters
    ----------
    arm : UrdfArm
        With flexible-joint data attached.
    theta : array_like, shape (n,)
        Motor positions (link side), rad.
    iterations : int, optional
        A fixed number of iterations (the thesis's n = 5); None: iterate until
        the step is below ``tol``.
    tol : float
        Step size at which the iteration stops, rad.
    max_iterations : int
        Limit of the convergent iteration.

    Returns
    -------
    ndarray, shape (n,)
    """
    theta = np.asarray(theta, dtype=np.float64)
    kinv = 1.0 / arm.joint_stiffness
    q = theta.copy()
    n_it = max_iterations if iterations is None else int(iterations)
    pin, model, data = arm._pin, arm.model, arm.data
    for _ in range(n_it):
        q_new = theta - kinv * pin.computeGeneralizedGravity(model, data, q)
        d = q_new - q
        q = q_new
        if iterations is None and max(d.max(), -d.min()) < tol:
            break
    return q


def link_side_pose_n(arm: UrdfArm, theta: np.ndarray, iterations: int | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pose and exact Jacobian of the task error evaluated at ``q_bar(theta)``.

    Parameters
    ----------
    arm : UrdfArm
    theta : array_like, shape (n,)
        Motor positions, rad.
    iterations : int, optional
        See :func:`static_link_position_n`.

    Returns
    -------
    q_bar : ndarray, shape (n,)
        rad.
    x : ndarray, shape (3,)
        ``Lambda(q_bar)``, m.
    R : ndarray, shape (3, 3)
        End-effector rotation at ``q_bar``.
    J_bar : ndarray, shape (6, n)
        ``J(q_bar) (I + K^{-1} dg/dq(q_bar))^{-1}``: the gradient of the pose
        at ``q_bar(theta)`` with respect to ``theta`` (linear rows m/rad,
        angular rows rad/rad, base axes).
    """
    qb = static_link_position_n(arm, theta, iterations)
    pin, model, data = arm._pin, arm.model, arm.data
    pin.computeJointJacobians(model, data, qb)
    oMf = pin.updateFramePlacement(model, data, arm.frame_id)
    x, R = np.array(oMf.translation), np.array(oMf.rotation)
    J = np.array(pin.getFrameJacobian(model, data, arm.frame_id, pin.LOCAL_WORLD_ALIGNED))
    G = np.array(pin.computeGeneralizedGravityDerivatives(model, data, qb))
    A = np.eye(arm.dof) + G.reshape(arm.dof, arm.dof) / arm.joint_stiffness[:, None]
    Jbar = np.linalg.solve(A.T, J.reshape(6, arm.dof).T).T
    return qb, x, R, Jbar


def quaternion_error(R: np.ndarray, R_ref: np.ndarray) -> tuple[float, np.ndarray]:
    """Unit quaternion ``(eta, eps)`` of ``R_ref^T R`` with ``eta >= 0``.

    Parameters
    ----------
    R, R_ref : array_like, shape (3, 3)
        Current and reference orientation (rotation matrices).

    Returns
    -------
    eta : float
        Scalar part, ``cos(phi/2)``.
    eps : ndarray, shape (3,)
        Vector part, ``sin(phi/2)`` times the axis in the reference frame.
    """
    Re = np.asarray(R_ref, dtype=np.float64).T @ np.asarray(R, dtype=np.float64)
    tr = np.trace(Re)
    # Shepperd's method, robust for every angle
    w = np.array([tr, Re[0, 0], Re[1, 1], Re[2, 2]])
    i = int(np.argmax(w))
    if i == 0:
        eta = 0.5 * np.sqrt(max(1.0 + tr, 0.0))
        s = 0.25 / eta
        eps = s * np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
    else:
        a = i - 1
        b, c = (a + 1) % 3, (a + 2) % 3
        ea = 0.5 * np.sqrt(max(1.0 + 2.0 * Re[a, a] - tr, 0.0))
        s = 0.25 / ea
        eta = s * (Re[c, b] - Re[b, c])
        eps = np.zeros(3)
        eps[a] = ea
        eps[b] = s * (Re[b, a] + Re[a, b])
        eps[c] = s * (Re[c, a] + Re[a, c])
    if eta < 0.0:
        eta, eps = -eta, -eps
    return float(eta), eps


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def task_potential_n(arm: UrdfArm, gains: CartesianGainsN, theta: np.ndarray, x_ref: np.ndarray,
                     R_ref: np.ndarray | None = None,
                     iterations: int | None = None) -> float:
    """Potential of the Cartesian springs at ``q_bar(theta)``, J.

    ``1/2 e^T K_x e + 2 eps^T K_o eps`` with ``e = Lambda(q_bar) - x_ref``.

    Parameters
    ----------
    arm : UrdfArm
    gains : CartesianGainsN
    theta : array_like, shape (n,)
        Motor positions, rad.
    x_ref : array_like, shape (3,)
        Reference position, m.
    R_ref : array_like, shape (3, 3), optional
        Reference orientation (needed when the orientation is controlled).
    iterations : int, optional
        See :func:`static_link_position_n`.
    """
    qb = static_link_position_n(arm, theta, iterations)
    x, R = arm.end_effector_pose(qb)
    e = x - np.asarray(x_ref, dtype=np.float64)
    V = 0.5 * e @ gains.stiffness @ e
    if R_ref is not None and np.any(gains.rotational_stiffness):
        _, eps = quaternion_error(R, R_ref)
        V += 2.0 * eps @ gains.rotational_stiffness @ eps
    return float(V)


def cartesian_input_n(arm: UrdfArm, gains: CartesianGainsN, theta: np.ndarray,
                      thetad: np.ndarray, x_ref: np.ndarray, xd_ref: np.ndarray | None = None,
                      R_ref: np.ndarray | None = None, theta_null: np.ndarray | None = None,
                      law: str = "cartesian", iterations: int | None = None,
                      stiffness: np.ndarray | None = None, damping: np.ndarray | None = None
                      ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Outer-loop torque ``u`` (n,) of the n-joint Cartesian impedance law, N m.

    Parameters
    ----------
    arm : UrdfArm
        With flexible-joint data attached.
    gains : CartesianGainsN
    theta, thetad : array_like, shape (n,)
        Motor positions (rad) and velocities (rad/s), link side.
    x_ref : array_like, shape (3,)
        Reference position, m.
    xd_ref : array_like, shape (3,), optional
        Reference velocity, m/s (zero if None).
    R_ref : array_like, shape (3, 3), optional
        Reference orientation (used when the rotational gains are non-zero).
    theta_null : array_like, shape (n,), optional
        Null-space rest configuration, rad (required with a null-space stiffness).
    law : {"cartesian", "gravity"}
        ``"gravity"``: zero-gravity mode, ``u = g(q_bar)``.
    iterations : int, optional
        Iterations of ``q_bar``; None: to convergence.
    stiffness, damping : array_like, shape (3, 3), optional
        K_x and D_x in force at this instant (a schedule); default the gains'.

    Returns
    -------
    u : ndarray, shape (n,)
    info : dict
        ``q_bar`` (n,), ``x`` (3,), ``R`` (3, 3), ``J_bar`` (6, n), ``force`` (3,)
        and ``moment`` (3,) of the law, N and N m.
    """
    theta = np.asarray(theta, dtype=np.float64)
    thetad = np.asarray(thetad, dtype=np.float64)
    qb, x, R, Jb = link_side_pose_n(arm, theta, iterations)
    u = arm.gravity(qb)
    info = {"q_bar": qb, "x": x, "R": R, "J_bar": Jb, "force": np.zeros(3),
            "moment": np.zeros(3)}
    if law == "gravity":
        return u, info
    if law != "cartesian":
        raise InputError(f"law: expected 'cartesian' or 'gravity', got {law!r}")
    Kx = gains.stiffness if stiffness is None else np.asarray(stiffness, dtype=np.float64)
    Dx = gains.damping if damping is None else np.asarray(damping, dtype=np.float64)
    w = Jb @ thetad
    xd_ref = np.zeros(3) if xd_ref is None else np.asarray(xd_ref, dtype=np.float64)
    F = -Kx @ (x - np.asarray(x_ref, dtype=np.float64)) - Dx @ (w[:3] - xd_ref)
    m = np.zeros(3)
    if gains.orientation:
        if R_ref is None:
            raise InputError("R_ref: expected a reference orientation with rotational gains")
        eta, eps = quaternion_error(R, R_ref)
        m = (-R @ (2.0 * (eta * np.eye(3) - _skew(eps)) @ (gains.rotational_stiffness @ eps))
             - gains.rotational_damping @ w[3:])
    u = u + Jb[:3].T @ F + Jb[3:].T @ m
    info["force"], info["moment"] = F, m
    if gains.nullspace:
        Jt = Jb if gains.orientation else Jb[:3]
        P = np.eye(arm.dof) - Jt.T @ np.linalg.solve(Jt @ Jt.T, Jt)
        t0 = -gains.nullspace_damping * (P @ thetad)
        if gains._null_k:
            if theta_null is None:
                raise InputError("theta_null: expected a null-space rest configuration")
            t0 = t0 - gains.nullspace_stiffness * (theta - np.asarray(theta_null))
        u = u + P @ t0
    return u, info


def motor_torque_n(rotor_inertia: np.ndarray, inertia_scaling: np.ndarray, u: np.ndarray,
                   tau: np.ndarray) -> np.ndarray:
    """Torque-feedback inner law (4.9) for n joints, N m.

    ``tau_m = B B_th^{-1} u + (I - B B_th^{-1}) tau``.

    Parameters
    ----------
    rotor_inertia, inertia_scaling : array_like, shape (n,)
        B and B_theta, kg m^2.
    u : array_like, shape (n,)
        Outer-loop torque, N m.
    tau : array_like, shape (n,)
        Measured joint torque, N m.
    """
    r = np.asarray(rotor_inertia, dtype=np.float64) / np.asarray(inertia_scaling)
    return r * np.asarray(u) + (1.0 - r) * np.asarray(tau)
