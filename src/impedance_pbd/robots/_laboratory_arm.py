"""The thesis's laboratory arm (appendix C, table 6.1)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd.defaults import IK_TOLERANCE
from impedance_pbd.errors import InputError
from impedance_pbd.robots._kernels import LAB_ARM, LAB_ARM_LAYOUT, LAB_ARM_MASS
from impedance_pbd.robots._robot import Robot, as_vector, check_branch, joint_trajectory_terms

__all__ = ["LaboratoryArm"]

GRAVITY = 9.81  # m/s^2, docs/theory.md §0 (the thesis gives no value)


def _generic_point(rho: float, phi: float, lam: float, kap: float, q1: float, q2: float):
    """Position, Jacobian and Hessian of a point fixed to the arm.

    Every point of interest of this arm (the tip (C.1)-(C.3) and the four
    centres of gravity (C.11)) has the form
    ``r = [rho c1 C - lam s1 + kap c1, -rho S, -rho s1 C - lam c1 - kap s1]``
    with ``C = cos(q2 + phi)``, ``S = sin(q2 + phi)``.

    Returns
    -------
    r : ndarray, shape (3,)
    J : ndarray, shape (3, 2)
        ``dr/dq``.
    H : ndarray, shape (3, 2, 2)
        ``d^2 r/dq_i dq_j``.
    """
    c1, s1 = math.cos(q1), math.sin(q1)
    C, S = math.cos(q2 + phi), math.sin(q2 + phi)
    r = np.array([rho * c1 * C - lam * s1 + kap * c1, -rho * S,
                  -rho * s1 * C - lam * c1 - kap * s1])
    J = np.array([[-rho * s1 * C - lam * c1 - kap * s1, -rho * c1 * S],
                  [0.0, -rho * C],
                  [-rho * c1 * C + lam * s1 - kap * c1, rho * s1 * S]])
    H = np.empty((3, 2, 2))
    H[:, 0, 0] = [-rho * c1 * C + lam * s1 - kap * c1, 0.0, rho * s1 * C + lam * c1 + kap * s1]
    H[:, 0, 1] = [rho * s1 * S, 0.0, rho * c1 * S]
    H[:, 1, 0] = H[:, 0, 1]
    H[:, 1, 1] = [-rho * c1 * C, rho * S, rho * s1 * C]
    return r, J, H


@dataclass(frozen=True, eq=False)
class LaboratoryArm(Robot):
    """2-DOF arm of appendix C.  Dimensions and masses as printed (SI).

    Kinematics follow the five-row DH table C.1 (rows 2 and 3 carry the joint
    angles q1, q2).  Dimensions, angles and masses are from appendix C; the
    motor data from table 6.1 (reflected rotor inertia 0.1592 kg m^2).

    Gravity acts along ``gravity_vector``; the default (0, 0, +g) reproduces
    the printed (C.12)-(C.13) (docs/theory.md §3.3 on the sign: Z points down).

    Assumption (not in the thesis): the thesis gives no inertia matrix for
    this arm, so M(q) and C are built from the four masses as point masses at
    their c.o.g. (C.11), ``M = sum_b m_b J_b^T J_b``.  Masses 1-3 move with
    link 2, mass 4 with link 1 only.  The c.o.g. 4 is taken as printed in
    (C.11) (``y = 0``; docs/theory.md §3.3 on table C.5, no effect on gravity).

    The joint stiffness is not given by the thesis; 5000 N m/rad per joint,
    as in the simulation, is assumed.
    """

    l: float = 0.085  # m, appendix C
    L1: float = 0.4  # m
    L2: float = 0.27  # m
    L3: float = 0.093  # m
    n: float = 0.463  # m, distance to c.o.g. 2 (table C.3)
    r: float = 0.5455  # m, distance to c.o.g. 3 (table C.4)
    beta: float = 0.3416  # rad
    gamma: float = 0.4785  # rad
    delta: float = 0.4532  # rad
    m1: float = 0.33  # kg
    m2: float = 0.225  # kg
    m3: float = 0.59  # kg
    m4: float = 0.3  # kg
    gravity_vector: tuple[float, float, float] = (0.0, 0.0, GRAVITY)  # m/s^2
    joint_stiffness: np.ndarray = field(default_factory=lambda: np.array([5000.0, 5000.0]))
    # N m/rad per joint (assumed, see above)
    rotor_inertia: np.ndarray = field(default_factory=lambda: np.array([0.1592, 0.1592]))
    # kg m^2 per joint, (B_m + B_g) i_total^2, table 6.1

    name = "laboratory"
    arm_id = LAB_ARM
    n_bodies = 4

    def __post_init__(self) -> None:
        for fname in ("l", "L1", "m1", "m2", "m3", "m4"):
            value = getattr(self, fname)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"LaboratoryArm.{fname}: expected a positive number, "
                                 f"got {value!r}")
        for fname in ("L2", "L3", "n", "r", "beta", "gamma", "delta"):
            value = getattr(self, fname)
            if not math.isfinite(value):
                raise InputError(f"LaboratoryArm.{fname}: expected a finite number, got {value!r}")
        g_vec = as_vector(self.gravity_vector, 3, "LaboratoryArm.gravity_vector")
        object.__setattr__(self, "gravity_vector", tuple(float(v) for v in g_vec))
        for fname in ("joint_stiffness", "rotor_inertia"):
            arr = as_vector(getattr(self, fname), 2, f"LaboratoryArm.{fname}").copy()
            if np.any(arr <= 0.0):
                raise InputError(f"LaboratoryArm.{fname}: expected positive values, got {arr}")
            arr.flags.writeable = False
            object.__setattr__(self, fname, arr)

    @property
    def a(self) -> float:
        """a = L3 sin(beta) - L2 cos(beta), m (C.1)."""
        return self.L3 * math.sin(self.beta) - self.L2 * math.cos(self.beta)

    @property
    def b(self) -> float:
        """b = L3 cos(beta) + L2 sin(beta) + L1, m (C.1)."""
        return self.L3 * math.cos(self.beta) + self.L2 * math.sin(self.beta) + self.L1

    @property
    def workspace_radius(self) -> float:
        """All tip positions lie on the sphere ``|x| = sqrt(a^2 + b^2 + l^2)``, m (C.6)."""
        return math.sqrt(self.a ** 2 + self.b ** 2 + self.l ** 2)

    def _points(self):
        """(mass, rho, phi, lam, kap) of the four c.o.g. (C.11)."""
        return (
            (self.m1, self.L1 / 2, 0.0, self.l, 0.0),
            (self.m2, self.n, self.gamma / 2, self.l, 0.0),
            (self.m3, self.r, self.delta, self.l, 0.0),
            (self.m4, 0.0, 0.0, 0.0, self.l / 2),
        )

    def kernel_params(self) -> np.ndarray:
        """Parameter vector (``robots._kernels.LAB_ARM_LAYOUT``)."""
        a, b = self.a, self.b
        return LAB_ARM_LAYOUT.pack(l=self.l, rho_tip=math.hypot(a, b),
                                   phi_tip=math.atan2(-a, b), g=self.gravity_vector,
                                   masses=[LAB_ARM_MASS.pack(m=m, rho=rho, phi=phi, lam=lam,
                                                             kap=kap)
                                           for m, rho, phi, lam, kap in self._points()])

    # ------------------------------------------------------------------
    # kinematics
    # ------------------------------------------------------------------
    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Tip position (C.1)-(C.3), shape (3,), m.

        Parameters
        ----------
        q : array_like, shape (2,)
            Link positions, rad.
        """
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        a, b, l = self.a, self.b, self.l
        return np.array([(a * s2 + b * c2) * c1 - l * s1,  # (C.1)
                         -b * s2 + a * c2,  # (C.2)
                         (-a * s2 - b * c2) * s1 - l * c1])  # (C.3)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Translational Jacobian (C.10), shape (3, 2), m/rad."""
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        a, b, l = self.a, self.b, self.l
        return np.array([[-(a * s2 + b * c2) * s1 - l * c1, (a * c2 - b * s2) * c1],
                         [0.0, -b * c2 - a * s2],
                         [-(a * s2 + b * c2) * c1 + l * s1, (-a * c2 + b * s2) * s1]])

    def end_effector_rotation(self, q: np.ndarray) -> np.ndarray:
        """Rotation of the last DH frame (row 5 of table C.1) in the base frame, (3, 3).

        Its x axis is along L3 and its z axis along the joint-2 axis (docs/theory.md §3.3
        NOTE, derived from the DH table; used for the tool-weight compensation
        of docs/theory.md §5.6).  The real F/T-sensor frame may differ by a constant
        rotation.
        """
        q1, q2 = as_vector(q, 2, "q")
        c1, s1 = math.cos(q1), math.sin(q1)
        cb, sb = math.cos(self.beta - q2), math.sin(self.beta - q2)
        return np.array([[c1 * cb, c1 * sb, -s1],
                         [sb, -cb, 0.0],
                         [-s1 * cb, -s1 * sb, -c1]])

    def tip_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`Robot.tip_poses` by the closed forms (C.1)-(C.3) and table C.1 on arrays."""
        q2, c1, s1, c2, s2, pos, rot = joint_trajectory_terms(q)
        a, b, l = self.a, self.b, self.l
        m = a * s2 + b * c2
        pos[:, 0] = m * c1 - l * s1  # (C.1)
        pos[:, 1] = -b * s2 + a * c2  # (C.2)
        pos[:, 2] = -m * s1 - l * c1  # (C.3)
        cb, sb = np.cos(self.beta - q2), np.sin(self.beta - q2)
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 0, 2] = c1 * cb, c1 * sb, -s1
        rot[:, 1, 0], rot[:, 1, 1] = sb, -cb
        rot[:, 2, 0], rot[:, 2, 1], rot[:, 2, 2] = -s1 * cb, -s1 * sb, -c1
        return pos, rot

    def inverse_kinematics(self, x: np.ndarray, branch: int = 1,
                           tol: float = IK_TOLERANCE) -> np.ndarray:
        """Closed-form inverse kinematics (C.4)-(C.9).

        Branch 1 has ``m = a s2 + b c2 = +mu``, branch 2 ``m = -mu``, with
        ``mu = sqrt(x^2 + z^2 - l^2)`` (C.6); q1 (C.7) and q2 (C.9) are paired
        within a branch.  (C.8) is used with the corrected forward matrix
        ``[[a, b], [-b, a]]`` (docs/theory.md §3.3).

        Parameters
        ----------
        x : array_like, shape (3,)
            Tip position, m.  Reachable points lie on the sphere
            ``|x| = sqrt(a^2 + b^2 + l^2)`` with ``x^2 + z^2 >= l^2``.
        branch : {1, 2}
            Solution 1 or 2 of (C.7)/(C.9).
        tol : float
            Largest accepted tip-position error of the solution, m.

        Returns
        -------
        ndarray, shape (2,)
            Link positions, rad.

        Raises
        ------
        InputError
            If ``x`` is not reachable within ``tol``.
        """
        px, py, pz = as_vector(x, 3, "x")
        branch = check_branch(branch)
        a, b, l = self.a, self.b, self.l
        r2 = px * px + pz * pz  # = l^2 + m^2 (C.6)
        if r2 < (l - tol) ** 2:
            raise InputError(f"x: {[px, py, pz]} is unreachable for the laboratory arm "
                             f"(x^2 + z^2 = {r2:.6g} m^2 < l^2 = {l * l:.6g} m^2)")
        mu = math.sqrt(max(r2 - l * l, 0.0))
        m = mu if branch == 1 else -mu
        # (C.4)/(C.7): [s1; c1] = [[-l, -m], [m, -l]] [x; z] / (m^2 + l^2)
        q1 = math.atan2((-px * l - pz * m) / r2, (px * m - l * pz) / r2)
        # (C.8)/(C.9): [s2; c2] = [[a, -b], [b, a]] [m; y] / (a^2 + b^2)
        ab2 = a * a + b * b
        q2 = math.atan2((a * m - b * py) / ab2, (b * m + a * py) / ab2)
        q = np.array([q1, q2])
        err = float(np.linalg.norm(self.forward_kinematics(q) - np.array([px, py, pz])))
        if not err <= tol:
            raise InputError(f"x: {[px, py, pz]} is not on the laboratory arm's workspace "
                             f"(sphere of radius {self.workspace_radius:.6g} m): the closest "
                             f"solution misses it by {err:.3g} m > tol = {tol:g} m")
        return q

    def branch_of(self, q: np.ndarray) -> int:
        """1 if ``a s2 + b c2 >= 0`` (solution 1 of (C.7)/(C.9)), else 2."""
        q = as_vector(q, 2, "q")
        return 1 if self.a * math.sin(q[1]) + self.b * math.cos(q[1]) >= 0.0 else 2

    # ------------------------------------------------------------------
    # dynamics (point-mass model, see the class docstring)
    # ------------------------------------------------------------------
    def body_masses(self) -> np.ndarray:
        """``(m1, m2, m3, m4)``, kg (appendix C)."""
        return np.array([self.m1, self.m2, self.m3, self.m4])

    def _point_data(self, q: np.ndarray):
        q1, q2 = as_vector(q, 2, "q")
        return [_generic_point(rho, phi, lam, kap, q1, q2)
                for _, rho, phi, lam, kap in self._points()]

    def cog_positions(self, q: np.ndarray) -> np.ndarray:
        """Centres of gravity (C.11), shape (4, 3), m."""
        return np.array([r for r, _, _ in self._point_data(q)])

    def cog_jacobians(self, q: np.ndarray) -> np.ndarray:
        """``d r_b/dq`` of (C.11), shape (4, 3, 2), m/rad."""
        return np.array([J for _, J, _ in self._point_data(q)])

    def cog_hessians(self, q: np.ndarray) -> np.ndarray:
        """``d^2 r_b/dq_i dq_j`` of (C.11), shape (4, 3, 2, 2), m/rad^2."""
        return np.array([H for _, _, H in self._point_data(q)])

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Point-mass inertia ``M = sum_b m_b J_b^T J_b``, shape (2, 2), kg m^2 (assumption)."""
        J = self.cog_jacobians(q)
        M = np.einsum("b,bxi,bxj->ij", self.body_masses(), J, J)
        return 0.5 * (M + M.T)  # exactly symmetric

    def mass_matrix_derivatives(self, q: np.ndarray) -> np.ndarray:
        """``dM[k] = sum_b m_b (H_bk^T J_b + J_b^T H_bk)``, shape (2, 2, 2)."""
        data = self._point_data(q)
        J = np.array([d[1] for d in data])
        H = np.array([d[2] for d in data])  # H[b, x, i, k]
        A = np.einsum("b,bxik,bxj->kij", self.body_masses(), H, J)
        return A + np.transpose(A, (0, 2, 1))
