"""The robot interface shared by the controllers and the simulator."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from impedance_pbd.defaults import IK_TOLERANCE
from impedance_pbd.errors import InputError

__all__ = ["Robot"]


def joint_trajectory_terms(q: np.ndarray) -> tuple[np.ndarray, ...]:
    """What the 2-joint closed forms on arrays start from (``Robot.tip_poses``).

    Parameters
    ----------
    q : array, shape (n, 2)
        Link positions, rad.

    Returns
    -------
    tuple
        ``q2, c1, s1, c2, s2`` (each shape (n,)) and empty ``position`` (n, 3)
        and zero ``rotation`` (n, 3, 3) arrays to fill.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    q1, q2 = q[:, 0], q[:, 1]
    n = q.shape[0]
    return (q2, np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2), np.empty((n, 3)),
            np.zeros((n, 3, 3)))


def as_vector(value, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float64 vector of shape ``(size,)``.

    Raises
    ------
    InputError
        If the shape is wrong or an entry is not finite.
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (size,):
        raise InputError(f"{name}: expected an array of shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected finite values, got {arr.tolist()}")
    return arr


def check_branch(branch) -> int:
    """Validate an inverse-kinematics branch number (1 or 2)."""
    if branch not in (1, 2) or isinstance(branch, bool):
        raise InputError(f"branch: expected 1 or 2, got {branch!r}")
    return int(branch)


class Robot(ABC):
    """A 2-DOF flexible-joint arm: kinematics and rigid-body link dynamics.

    The link side obeys ``M(q) qdd + C(q, qd) qd + g(q) = tau + tau_ext``
    (thesis (4.1)); the motor side and the joint springs are handled by the
    simulator with :attr:`joint_stiffness` and :attr:`rotor_inertia`.
    All methods take a single configuration (no batching) and return new
    float64 arrays; everything is SI (m, rad, kg, N, N m, J).

    Interface (what a third arm must provide)
    -----------------------------------------
    Attributes
        ``name`` (str, scenario name), ``arm_id`` (int, kernel dispatch id in
        :mod:`impedance_pbd.robots._kernels`), ``dof`` (2),
        ``gravity_vector`` (3-tuple, m/s^2, gravitational acceleration in the
        base frame), ``joint_stiffness`` (ndarray (2,), K, N m/rad),
        ``rotor_inertia`` (ndarray (2,), B reflected to the link side, kg m^2).
    Abstract methods
        :meth:`kernel_params` -> (n_param,) float64 vector for the kernels;
        :meth:`forward_kinematics` q (2,) -> x (3,), m;
        :meth:`jacobian` q (2,) -> J (3, 2), ``J[i, j] = dx_i/dq_j``, m/rad;
        :meth:`inverse_kinematics` x (3,), branch -> q (2,);
        :meth:`branch_of` q (2,) -> 1 or 2;
        :meth:`end_effector_rotation` q (2,) -> R (3, 3), tip frame in base;
        :meth:`mass_matrix` q (2,) -> M (2, 2), kg m^2;
        :meth:`mass_matrix_derivatives` q (2,) -> dM (2, 2, 2),
        ``dM[i] = dM/dq_i``;
        :meth:`body_masses` -> (n_bodies,), kg;
        :meth:`cog_positions` q (2,) -> (n_bodies, 3), m;
        :meth:`cog_jacobians` q (2,) -> (n_bodies, 3, 2);
        :meth:`cog_hessians` q (2,) -> (n_bodies, 3, 2, 2),
        ``H[b, :, i, j] = d^2 r_b / dq_i dq_j``.
    Provided here from the above
        :meth:`christoffel_symbols`, :meth:`coriolis_matrix` (Spong's
        convention, thesis (B.17)-(B.18)), :meth:`potential_energy`,
        :meth:`gravity` ``= (dV/dq)^T`` and :meth:`gravity_jacobian`, all from
        the c.o.g. data and ``gravity_vector`` (thesis (4.1); on the gravity
        direction, docs/theory.md §3.2 and §8.10).

    A new arm also needs kernels and a dispatch branch in
    :mod:`impedance_pbd.robots._kernels` (the simulator's hot loop), and a
    test that they equal the plain models here.
    """

    name: str
    arm_id: int
    dof: int = 2
    gravity_vector: tuple[float, float, float]
    joint_stiffness: np.ndarray
    rotor_inertia: np.ndarray

    if TYPE_CHECKING:  # every concrete arm defines it (a property)
        @property
        def workspace_radius(self) -> float:
            """Radius of the sphere the end-effector reaches, m."""
            ...

    # ------------------------------------------------------------------
    # abstract interface
    # ------------------------------------------------------------------
    @abstractmethod
    def kernel_params(self) -> np.ndarray:
        """Flat float64 parameter vector for the compiled kernels."""

    @abstractmethod
    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """End-effector position ``x = Lambda(q)``.

        Parameters
        ----------
        q : array_like, shape (2,)
            Link positions, rad.

        Returns
        -------
        ndarray, shape (3,)
            Tip position in the base frame, m.
        """

    @abstractmethod
    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Translational Jacobian ``J = dx/dq``, shape (3, 2), m/rad."""

    @abstractmethod
    def inverse_kinematics(self, x: np.ndarray, branch: int = 1,
                           tol: float = IK_TOLERANCE) -> np.ndarray:
        """Link positions that put the tip at ``x``.

        Parameters
        ----------
        x : array_like, shape (3,)
            Tip position in the base frame, m.
        branch : {1, 2}
            Which of the two closed-form solutions (thesis numbering).
        tol : float
            Largest accepted distance (m) between ``x`` and the tip position
            of the returned configuration.

        Returns
        -------
        ndarray, shape (2,)
            ``q`` in (-pi, pi], rad.

        Raises
        ------
        InputError
            If ``x`` is not on the arm's (2-D) workspace within ``tol``.
        """

    @abstractmethod
    def branch_of(self, q: np.ndarray) -> int:
        """The inverse-kinematics branch (1 or 2) that contains ``q``."""

    @abstractmethod
    def end_effector_rotation(self, q: np.ndarray) -> np.ndarray:
        """Orientation of the last DH frame in the base frame, shape (3, 3)."""

    def tip_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip positions and end-effector rotations of a whole joint trajectory.

        This default evaluates :meth:`forward_kinematics` and
        :meth:`end_effector_rotation` sample by sample; the thesis's arms
        override it with their closed forms on arrays (same values).

        Parameters
        ----------
        q : array, shape (n, 2)
            Link positions, rad.

        Returns
        -------
        position : array, shape (n, 3)
            m, base frame.
        rotation : array, shape (n, 3, 3)
            End-effector frame in the base frame.
        """
        q = np.asarray(q, dtype=float)
        pos = np.array([self.forward_kinematics(qk) for qk in q]).reshape(-1, 3)
        rot = np.array([self.end_effector_rotation(qk) for qk in q]).reshape(-1, 3, 3)
        return pos, rot

    @abstractmethod
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Link inertia matrix ``M(q)``, shape (2, 2), kg m^2 (symmetric, p.d.)."""

    @abstractmethod
    def mass_matrix_derivatives(self, q: np.ndarray) -> np.ndarray:
        """``dM[i] = dM/dq_i``, shape (2, 2, 2), kg m^2/rad."""

    @abstractmethod
    def body_masses(self) -> np.ndarray:
        """Masses of the bodies whose c.o.g. :meth:`cog_positions` returns, kg."""

    @abstractmethod
    def cog_positions(self, q: np.ndarray) -> np.ndarray:
        """Centres of gravity in the base frame, shape (n_bodies, 3), m."""

    @abstractmethod
    def cog_jacobians(self, q: np.ndarray) -> np.ndarray:
        """``d r_b / dq``, shape (n_bodies, 3, 2), m/rad."""

    @abstractmethod
    def cog_hessians(self, q: np.ndarray) -> np.ndarray:
        """``d^2 r_b / dq_i dq_j``, shape (n_bodies, 3, 2, 2), m/rad^2."""

    # ------------------------------------------------------------------
    # derived quantities
    # ------------------------------------------------------------------
    def christoffel_symbols(self, q: np.ndarray) -> np.ndarray:
        """Christoffel symbols of the first kind, Spong's convention (B.18).

        ``c[i, j, k] = 1/2 (dm_kj/dq_i + dm_ki/dq_j - dm_ij/dq_k)``.

        Parameters
        ----------
        q : array_like, shape (2,)
            Link positions, rad.

        Returns
        -------
        ndarray, shape (2, 2, 2)
            ``c[i, j, k]``, kg m^2/rad.
        """
        dM = self.mass_matrix_derivatives(q)  # dM[i, a, b] = d m_ab / d q_i
        # term1[i,j,k] = dm_kj/dq_i, term2 = dm_ki/dq_j, term3 = dm_ij/dq_k
        term1 = np.einsum("ikj->ijk", dM)
        term2 = np.einsum("jki->ijk", dM)
        term3 = np.einsum("kij->ijk", dM)
        return 0.5 * (term1 + term2 - term3)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix ``C(q, qd)`` with ``C_kj = sum_i c_ijk qd_i``.

        With this choice ``Mdot - 2 C`` is skew-symmetric (Property 4.2) and
        ``(C qd)_k = sum_ij c_ijk qd_i qd_j`` (B.18).

        Parameters
        ----------
        q, qd : array_like, shape (2,)
            Link positions (rad) and velocities (rad/s).

        Returns
        -------
        ndarray, shape (2, 2)
            N m s/rad.
        """
        qd = as_vector(qd, self.dof, "qd")
        c = self.christoffel_symbols(q)
        return np.einsum("ijk,i->kj", c, qd)

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential ``V_g(q) = -sum_b m_b g_vec . r_b(q)``, J."""
        r = self.cog_positions(q)
        g_vec = np.asarray(self.gravity_vector, dtype=np.float64)
        return float(-np.sum(self.body_masses() * (r @ g_vec)))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque ``g(q) = (dV_g/dq)^T``, shape (2,), N m (thesis (4.1))."""
        Jc = self.cog_jacobians(q)
        g_vec = np.asarray(self.gravity_vector, dtype=np.float64)
        return -np.einsum("b,bij,i->j", self.body_masses(), Jc, g_vec)

    def gravity_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``G[i, j] = dg_i/dq_j``, shape (2, 2), N m/rad (Hessian of V_g)."""
        H = self.cog_hessians(q)
        g_vec = np.asarray(self.gravity_vector, dtype=np.float64)
        return -np.einsum("b,bxij,x->ij", self.body_masses(), H, g_vec)

    def velocity_product(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``h = C(q, qd) qd``, shape (2,), N m (the kernels' ``h``)."""
        qd = as_vector(qd, self.dof, "qd")
        return self.coriolis_matrix(q, qd) @ qd
