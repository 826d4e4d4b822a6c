"""Serial arms with n joints from a URDF, modelled by Pinocchio.

:class:`UrdfArm` is the n-joint counterpart of the thesis's two 2-DOF arms: it
parses a URDF with Pinocchio (PyPI ``pin``, the ``arms`` extra), optionally
locks joints that are not part of the arm (a gripper's fingers) with
Pinocchio's reduced model, and gives the end-effector frame's pose, its
6 x n geometric Jacobian and the rigid-body link dynamics
``M(q) qdd + C(q, qd) qd + g(q) = tau + J^T f_ext`` (thesis (4.1) for n
joints) from Pinocchio's algorithms (CRBA, RNEA, ABA, Coriolis matrix,
generalized gravity and its derivative).

The flexible-joint data (joint stiffness K, reflected rotor inertia B, joint
damping, motor friction, torque limits; thesis (4.2)-(4.5) per joint) live in
:class:`impedance_pbd.robots.FlexibleJoints`, attached as ``arm.joints``.

Pinocchio is imported when an arm is built, not when this module is imported,
so the thesis's arms work without it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from impedance_pbd.defaults import GRAVITY
from impedance_pbd.errors import InputError

if TYPE_CHECKING:
    from impedance_pbd.robots._flexible import FlexibleJoints

__all__ = ["UrdfArm", "JointLimits", "import_pinocchio"]


def import_pinocchio():
    """Return the ``pinocchio`` module, or raise an ``ImportError`` saying how to install it."""
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("arms from URDF need Pinocchio: pip install 'impedance-pbd[arms]' "
                          "(PyPI package 'pin')") from exc
    return pinocchio


@dataclass(frozen=True)
class JointLimits:
    """Joint limits of an arm read from its URDF, per joint, shape (n,).

    Attributes
    ----------
    lower, upper : ndarray, shape (n,)
        Position limits, rad (m for prismatic joints); +-inf where the URDF has none.
    velocity : ndarray, shape (n,)
        Velocity limits, rad/s.
    effort : ndarray, shape (n,)
        Torque limits, N m.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def violations(self, q: np.ndarray, margin: float = 0.0) -> list[int]:
        """Indices of the joints of ``q`` (n,) outside ``[lower + margin, upper - margin]``."""
        q = np.asarray(q, dtype=np.float64)
        bad = (q < self.lower + margin) | (q > self.upper - margin)
        return [int(i) for i in np.flatnonzero(bad)]


class UrdfArm:
    """A serial arm with n one-degree-of-freedom joints, built from a URDF.

    Parameters
    ----------
    urdf : str or os.PathLike
        Path of the URDF file, or the URDF text itself (a string starting with ``<``).
    ee_frame : str
        Name of the end-effector (tool) frame: a link or fixed joint of the URDF.
    locked_joints : sequence of str, optional
        Joints removed from the model and held at ``locked_positions`` (Pinocchio's
        ``buildReducedModel``), e.g. a gripper's finger joints.
    locked_positions : dict of str to float, optional
        Position of each locked joint (default 0), rad or m.
    gravity_vector : sequence of 3 floats
        Gravitational acceleration in the base frame, m/s^2 (default ``(0, 0, -9.81)``).
    name : str, optional
        Name of the arm (default: the URDF's robot name).
    joints : FlexibleJoints, optional
        Flexible-joint data for the n joints (default: none attached; the
        simulator needs them).

    Attributes
    ----------
    dof : int
        Number of joints n.
    joint_names : tuple of str
        Names of the n joints in the order of ``q``.
    limits : JointLimits
        Position, velocity and effort limits, shape (n,) each.
    model, data : pinocchio.Model, pinocchio.Data
        The (reduced) Pinocchio model and its workspace.

    Notes
    -----
    Every method takes one configuration ``q`` of shape (n,) (rad) and returns
    new float64 arrays; units are SI.  The Jacobians are those of the
    end-effector frame's origin in the base frame's axes (Pinocchio's
    ``LOCAL_WORLD_ALIGNED``): rows 0-2 map ``qd`` to the linear velocity
    (m/s), rows 3-5 to the angular velocity (rad/s).
    """

    home: np.ndarray | None  # ready pose (n,), rad: set by ArmConfig.build (no default)

    def __init__(self, urdf: str | os.PathLike, ee_frame: str,
                 locked_joints: Sequence[str] = (),
                 locked_positions: Mapping[str, float] | None = None,
                 gravity_vector: Sequence[float] = GRAVITY, name: str | None = None,
                 joints: FlexibleJoints | None = None) -> None:
        pin = import_pinocchio()
        self._pin = pin
        text = str(urdf)
        try:
            if text.lstrip().startswith("<"):
                full = pin.buildModelFromXML(text)
                source = "<urdf text>"
            else:
                if not os.path.isfile(text):
                    raise InputError(f"urdf: no such file {text!r}")
                full = pin.buildModelFromUrdf(text)
                source = text
        except InputError:
            raise
        except (RuntimeError, ValueError) as exc:
            raise InputError(f"urdf: cannot parse {text[:80]!r}: {exc}") from exc
        locked_positions = dict(locked_positions or {})
        lock_ids = []
        q_ref = pin.neutral(full)
        for jn in locked_joints:
            if not full.existJointName(jn):
                raise InputError(f"locked_joints: no joint {jn!r} in {source}")
            jid = full.getJointId(jn)
            lock_ids.append(jid)
            q_ref[full.joints[jid].idx_q] = float(locked_positions.get(jn, 0.0))
        unknown = set(locked_positions) - set(locked_joints)
        if unknown:
            raise InputError(f"locked_positions: {sorted(unknown)} are not locked joints")
        model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full
        if model.nq != model.nv:
            raise InputError(f"urdf {source}: expected one-degree-of-freedom joints "
                             f"(revolute or prismatic), got nq={model.nq}, nv={model.nv}")
        if model.nv < 1:
            raise InputError(f"urdf {source}: the model has no movable joint")
        if not model.existFrame(ee_frame):
            frames = sorted({f.name for f in model.frames})
            raise InputError(f"ee_frame: no frame {ee_frame!r} in {source}; frames: "
                             f"{', '.join(frames)}")
        self.ee_frame = ee_frame
        self.frame_id = model.getFrameId(ee_frame)
        parent = model.frames[self.frame_id].parentJoint
        chain = set(int(j) for j in model.supports[parent]) - {0}
        off = [model.names[j] for j in range(1, model.njoints) if j not in chain]
        if off:
            raise InputError(f"urdf {source}: joints {off} do not move {ee_frame!r}; the arm "
                             f"must be a serial chain to the end-effector (lock them with "
                             f"locked_joints)")
        self.model = model
        self.data = model.createData()
        self.dof = int(model.nv)
        self.joint_names = tuple(model.names[j] for j in range(1, model.njoints))
        self.name = name or full.name or "urdf-arm"
        self.source = source
        self.gravity_vector = tuple(float(v) for v in gravity_vector)
        g = np.asarray(self.gravity_vector)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise InputError(f"gravity_vector: expected 3 finite numbers, got {gravity_vector!r}")
        model.gravity = pin.Motion(g, np.zeros(3))
        self.limits = JointLimits(
            lower=np.array(model.lowerPositionLimit, dtype=np.float64),
            upper=np.array(model.upperPositionLimit, dtype=np.float64),
            velocity=np.array(model.velocityLimit, dtype=np.float64),
            effort=np.array(model.effortLimit, dtype=np.float64))
        self.joints: FlexibleJoints | None = None
        if joints is not None:
            self.attach_joints(joints)

    # ------------------------------------------------------------------
    # flexible joints
    # ------------------------------------------------------------------
    def attach_joints(self, joints: FlexibleJoints) -> None:
        """Attach :class:`FlexibleJoints` for the n joints (checks their size)."""
        if joints.dof != self.dof:
            raise InputError(f"joints: expected data for {self.dof} joints, got {joints.dof}")
        self.joints = joints

    @property
    def joint_stiffness(self) -> np.ndarray:
        """K, shape (n,), N m/rad (from the attached :class:`FlexibleJoints`)."""
        return self._require_joints().stiffness

    @property
    def rotor_inertia(self) -> np.ndarray:
        """B reflected to the link side, shape (n,), kg m^2."""
        return self._require_joints().rotor_inertia

    def _require_joints(self) -> FlexibleJoints:
        if self.joints is None:
            raise InputError(f"arm {self.name!r}: no flexible-joint data attached "
                             f"(FlexibleJoints)")
        return self.joints

    # ------------------------------------------------------------------
    # kinematics
    # ------------------------------------------------------------------
    def _q(self, q, name: str = "q") -> np.ndarray:
        a = np.asarray(q, dtype=np.float64)
        if a.shape != (self.dof,):
            raise InputError(f"{name}: expected shape ({self.dof},), got {a.shape}")
        return a

    def end_effector_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,), m, and rotation (3, 3) of the end-effector frame in the base frame.

        Parameters
        ----------
        q : array_like, shape (n,)
            Link positions, rad.
        """
        pin = self._pin
        q = self._q(q)
        pin.forwardKinematics(self.model, self.data, q)
        oMf = pin.updateFramePlacement(self.model, self.data, self.frame_id)
        return np.array(oMf.translation), np.array(oMf.rotation)

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """End-effector position ``x = Lambda(q)``, shape (3,), m (q: (n,), rad)."""
        return self.end_effector_pose(q)[0]

    def end_effector_rotation(self, q: np.ndarray) -> np.ndarray:
        """Rotation of the end-effector frame in the base frame, shape (3, 3) (q: (n,), rad)."""
        return self.end_effector_pose(q)[1]

    def geometric_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian of the end-effector frame, shape (6, n).

        Parameters
        ----------
        q : array_like, shape (n,)
            Link positions, rad.

        Returns
        -------
        ndarray, shape (6, n)
            Rows 0-2: linear velocity of the frame origin (m/rad); rows 3-5:
            angular velocity (rad/rad), both in the base frame's axes.
        """
        q = self._q(q)
        return np.array(self._pin.computeFrameJacobian(
            self.model, self.data, q, self.frame_id,
            self._pin.LOCAL_WORLD_ALIGNED)).reshape(6, self.dof)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Translational Jacobian ``dx/dq``, shape (3, n), m/rad (q: (n,), rad)."""
        return self.geometric_jacobian(q)[:3]

    def inverse_kinematics(self, x: np.ndarray, q0: ArrayLike, rotation: ArrayLike | None = None,
                           tol: float = 1e-9, max_iterations: int = 200,
                           damping: float = 1e-6) -> np.ndarray:
        """Link positions that put the end-effector at ``x`` (and ``rotation``).

        Damped least squares (Levenberg-Marquardt) from ``q0``; for a redundant
        arm the solution nearest ``q0`` in the sense of the iteration.

        Parameters
        ----------
        x : array_like, shape (3,)
            Target position in the base frame, m.
        q0 : array_like, shape (n,)
            Initial guess, rad.
        rotation : array_like, shape (3, 3), optional
            Target orientation; None: position only.
        tol : float
            Accepted error norm (m, and rad for the orientation).
        max_iterations : int
            Iteration limit.
        damping : float
            Levenberg-Marquardt damping.

        Returns
        -------
        ndarray, shape (n,)
            rad.

        Raises
        ------
        InputError
            If the iteration does not reach ``tol`` or leaves the joint limits.
        """
        pin = self._pin
        x = np.asarray(x, dtype=np.float64)
        q = self._q(q0, "q0").copy()
        Rd = None if rotation is None else np.asarray(rotation, dtype=np.float64)
        err = np.inf
        for _ in range(int(max_iterations)):
            p, R = self.end_effector_pose(q)
            e = x - p
            J = self.geometric_jacobian(q)
            if Rd is not None:
                e = np.concatenate([e, R @ pin.log3(R.T @ Rd)])
            else:
                J = J[:3]
            err = float(np.linalg.norm(e))
            if err < tol:
                break
            q = q + J.T @ np.linalg.solve(J @ J.T + damping * np.eye(J.shape[0]), e)
        if err >= tol:
            raise InputError(f"inverse_kinematics: target {x.tolist()} not reached "
                             f"(error {err:.3g}) from q0; out of reach?")
        bad = self.limits.violations(q)
        if bad:
            raise InputError(f"inverse_kinematics: solution outside the limits of joints "
                             f"{[self.joint_names[i] for i in bad]}")
        return q

    # ------------------------------------------------------------------
    # dynamics (Pinocchio)
    # ------------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Link inertia matrix ``M(q)`` by CRBA, shape (n, n), kg m^2 (q: (n,), rad)."""
        M = np.array(self._pin.crba(self.model, self.data, self._q(q))).reshape(self.dof,
                                                                                 self.dof)
        return np.triu(M) + np.triu(M, 1).T

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix ``C(q, qd)``, shape (n, n), N m s/rad.

        Pinocchio's factorisation, with ``Mdot - 2 C`` skew-symmetric.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Link positions (rad) and velocities (rad/s).
        """
        return np.array(self._pin.computeCoriolisMatrix(
            self.model, self.data, self._q(q), self._q(qd, "qd"))).reshape(self.dof, self.dof)

    def velocity_product(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``h = C(q, qd) qd``, shape (n,), N m (RNEA with zero acceleration, minus gravity).

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Link positions (rad) and velocities (rad/s).
        """
        q, qd = self._q(q), self._q(qd, "qd")
        nle = np.array(self._pin.nonLinearEffects(self.model, self.data, q, qd))
        return nle - self.gravity(q)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque ``g(q) = (dV_g/dq)^T``, shape (n,), N m (q: (n,), rad)."""
        return np.array(self._pin.computeGeneralizedGravity(self.model, self.data, self._q(q)))

    def gravity_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``G[i, j] = dg_i/dq_j``, shape (n, n), N m/rad (q: (n,), rad)."""
        return np.array(self._pin.computeGeneralizedGravityDerivatives(
            self.model, self.data, self._q(q))).reshape(self.dof, self.dof)

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential ``V_g(q) = -sum_b m_b g . c_b(q)``, J (q: (n,), rad)."""
        return float(self._pin.computePotentialEnergy(self.model, self.data, self._q(q)))

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Link acceleration ``M^{-1} (tau - C qd - g)`` by ABA, shape (n,), rad/s^2.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Link positions (rad) and velocities (rad/s).
        tau : array_like, shape (n,)
            Joint torque acting on the links (spring torque plus ``J^T f_ext``), N m.
        """
        return np.array(self._pin.aba(self.model, self.data, self._q(q), self._q(qd, "qd"),
                                      self._q(tau, "tau")))

    def total_mass(self) -> float:
        """Mass of all moving bodies (and the locked ones), kg."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def __repr__(self) -> str:
        return (f"UrdfArm(name={self.name!r}, dof={self.dof}, ee_frame={self.ee_frame!r}, "
                f"source={self.source!r})")
