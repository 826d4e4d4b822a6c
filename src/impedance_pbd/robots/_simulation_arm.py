"""The thesis's simulation arm (appendix B, tables B.1-B.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impedance_pbd.defaults import IK_TOLERANCE
from impedance_pbd.errors import InputError
from impedance_pbd.robots._kernels import SIM_ARM, SIM_ARM_LAYOUT
from impedance_pbd.robots._robot import Robot, as_vector, check_branch, joint_trajectory_terms

__all__ = ["SimulationArm"]

GRAVITY = 9.81  # m/s^2, docs/theory.md §0 (the thesis gives no value)


@dataclass(frozen=True, eq=False)
class SimulationArm(Robot):
    """2-DOF arm of appendix B.  All values SI, from table B.2.

    Kinematics follow the DH table B.1 (``A_i = Rot_z(theta_i) Trans_z(d_i)
    Trans_x(a_i) Rot_x(alpha_i)``; link 1: alpha = -pi/2, a = 0, d = 0;
    link 2: alpha = 0, a = L, d = l).  The link-1 c.o.g. lies at ``l1cz`` on
    the frame-1 z axis, the link-2 c.o.g. at ``o2 - l2cx x2 - l2cy y2``
    (frame-2 axes); the inertia tensors are about the c.o.g. in link frames 1
    and 2 (docs/theory.md §3.2, verified with sympy and, in the tests, with Pinocchio).

    The products of inertia (table B.2: all zero) are the off-diagonal
    *entries* of the symmetric inertia tensor (``I2xy = I[0, 1] = -int x y
    dm``), which is how they enter the printed (B.16).  Only ``I1yy`` of
    link 1 enters M (link 1 rotates about its y axis).  The compiled kernels
    support zero products only; :meth:`kernel_params` refuses others.

    Gravity acts along ``gravity_vector`` in the base frame; the default
    (0, -g, 0) reproduces the printed gravity torque (B.19) (docs/theory.md §3.2
    +Y0 points up).

    ``l2cy = 0.803 m`` is used as printed although it is longer than the link
    (docs/theory.md §3.2; table B.2's ``a = 0.803 m`` is unused).  The joint
    stiffness 5000 is read as N m/rad (docs/theory.md §3.2 on its unit).
    """

    l: float = 0.05  # m, offset along z1 (DH d_2), table B.2
    L: float = 0.7  # m, link-2 length (DH a_2), table B.2
    l1cz: float = 0.025  # m, link-1 c.o.g. along z1, table B.2
    l2cx: float = 0.4667  # m, link-2 c.o.g. offset along -x2, table B.2
    l2cy: float = 0.803  # m, link-2 c.o.g. offset along -y2 (as printed, docs/theory.md §8.9)
    m1: float = 0.6  # kg, table B.2
    m2: float = 2.0  # kg, table B.2
    I1xx: float = 0.00035  # kg m^2, table B.2
    I1yy: float = 0.00035  # kg m^2, table B.2
    I1zz: float = 0.0006375  # kg m^2, table B.2
    I2xx: float = 0.0031875  # kg m^2, table B.2
    I2yy: float = 0.0019125  # kg m^2, table B.2
    I2zz: float = 0.00105  # kg m^2, table B.2
    gravity_vector: tuple[float, float, float] = (0.0, -GRAVITY, 0.0)  # m/s^2
    joint_stiffness: np.ndarray = field(default_factory=lambda: np.array([5000.0, 5000.0]))
    # N m/rad per joint (table B.2 prints "N/m", docs/theory.md §3.2)
    rotor_inertia: np.ndarray = field(default_factory=lambda: np.array([0.1592, 0.1592]))
    # kg m^2 per joint, reflected to the link side (table B.2 / 6.1)
    # products of inertia (tensor entries, symmetric), table B.2: all zero
    I1xy: float = 0.0  # kg m^2
    I1xz: float = 0.0  # kg m^2
    I1yz: float = 0.0  # kg m^2
    I2xy: float = 0.0  # kg m^2
    I2xz: float = 0.0  # kg m^2
    I2yz: float = 0.0  # kg m^2

    name = "simulation"
    arm_id = SIM_ARM
    n_bodies = 2

    def __post_init__(self) -> None:
        for fname in ("l", "L", "m1", "m2"):
            value = getattr(self, fname)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"SimulationArm.{fname}: expected a positive number, "
                                 f"got {value!r}")
        for fname in ("l1cz", "l2cx", "l2cy", "I1xx", "I1yy", "I1zz", "I2xx", "I2yy", "I2zz",
                      "I1xy", "I1xz", "I1yz", "I2xy", "I2xz", "I2yz"):
            value = getattr(self, fname)
            if not math.isfinite(value):
                raise InputError(f"SimulationArm.{fname}: expected a finite number, got {value!r}")
        for tensor, label in ((self.inertia_tensor_1, "link 1"), (self.inertia_tensor_2, "link 2")):
            if np.linalg.eigvalsh(tensor).min() < 0.0:
                raise InputError(f"SimulationArm: the {label} inertia tensor must be positive "
                                 f"semidefinite, got eigenvalues {np.linalg.eigvalsh(tensor)}")
        g_vec = as_vector(self.gravity_vector, 3, "SimulationArm.gravity_vector")
        object.__setattr__(self, "gravity_vector", tuple(float(v) for v in g_vec))
        for fname in ("joint_stiffness", "rotor_inertia"):
            arr = as_vector(getattr(self, fname), 2, f"SimulationArm.{fname}").copy()
            if np.any(arr <= 0.0):
                raise InputError(f"SimulationArm.{fname}: expected positive values, got {arr}")
            arr.flags.writeable = False
            object.__setattr__(self, fname, arr)

    # ------------------------------------------------------------------
    @property
    def inertia_tensor_1(self) -> np.ndarray:
        """Link-1 inertia tensor about its c.o.g. in frame 1, (3, 3), kg m^2 (B.15)."""
        return np.array([[self.I1xx, self.I1xy, self.I1xz],
                         [self.I1xy, self.I1yy, self.I1yz],
                         [self.I1xz, self.I1yz, self.I1zz]])

    @property
    def inertia_tensor_2(self) -> np.ndarray:
        """Link-2 inertia tensor about its c.o.g. in frame 2, (3, 3), kg m^2 (B.15)."""
        return np.array([[self.I2xx, self.I2xy, self.I2xz],
                         [self.I2xy, self.I2yy, self.I2yz],
                         [self.I2xz, self.I2yz, self.I2zz]])

    @property
    def workspace_radius(self) -> float:
        """All tip positions lie on the sphere ``|x| = sqrt(L^2 + l^2)``, m ((B.2))."""
        return math.hypot(self.L, self.l)

    def kernel_params(self) -> np.ndarray:
        """Parameter vector (``robots._kernels.SIM_ARM_LAYOUT``).

        Raises
        ------
        InputError
            If a link-2 product of inertia is non-zero (the kernels assume
            the zero products of table B.2).
        """
        products = {"I2xy": self.I2xy, "I2xz": self.I2xz, "I2yz": self.I2yz}
        if any(v != 0.0 for v in products.values()):
            raise InputError("SimulationArm.kernel_params: the compiled kernels support zero "
                             f"link-2 products of inertia only (table B.2), got {products}")
        gx, gy, gz = self.gravity_vector
        return SIM_ARM_LAYOUT.pack(
            l=self.l, L=self.L, l1cz=self.l1cz, l2cx=self.l2cx, l2cy=self.l2cy, m1=self.m1,
            m2=self.m2, I1yy=self.I1yy, I2xx=self.I2xx, I2yy=self.I2yy, I2zz=self.I2zz,
            g=(gx, gy, gz))

    # ------------------------------------------------------------------
    # kinematics
    # ------------------------------------------------------------------
    def link_transform(self, q: np.ndarray) -> np.ndarray:
        """Homogeneous transform ``T02 = A1 A2`` of the tip frame, (4, 4) (B.2)."""
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        L, l = self.L, self.l
        return np.array([[c1 * c2, -c1 * s2, -s1, L * c1 * c2 - l * s1],
                         [s1 * c2, -s1 * s2, c1, L * s1 * c2 + l * c1],
                         [-s2, -c2, 0.0, -L * s2],
                         [0.0, 0.0, 0.0, 1.0]])

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Tip position (B.3)-(B.5), shape (3,), m.

        Parameters
        ----------
        q : array_like, shape (2,)
            Link positions, rad.
        """
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        L, l = self.L, self.l
        return np.array([L * c1 * c2 - l * s1,  # (B.3)
                         L * s1 * c2 + l * c1,  # (B.4)
                         -L * s2])  # (B.5)

    def geometric_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian (B.14): rows 0-2 linear, rows 3-5 angular, shape (6, 2)."""
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        L, l = self.L, self.l
        return np.array([[-L * s1 * c2 - l * c1, -L * c1 * s2],
                         [L * c1 * c2 - l * s1, -L * s1 * s2],
                         [0.0, -L * c2],
                         [0.0, -s1],
                         [0.0, c1],
                         [1.0, 0.0]])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Translational Jacobian, rows 1-3 of (B.14), shape (3, 2), m/rad."""
        return self.geometric_jacobian(q)[:3]

    def end_effector_rotation(self, q: np.ndarray) -> np.ndarray:
        """Rotation of frame 2 in the base frame, the upper-left block of (B.2), (3, 3)."""
        return self.link_transform(q)[:3, :3]

    def tip_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`Robot.tip_poses` by the closed forms (B.2)-(B.5) on arrays."""
        q2, c1, s1, c2, s2, pos, rot = joint_trajectory_terms(q)
        L, l = self.L, self.l
        pos[:, 0] = L * c1 * c2 - l * s1  # (B.3)
        pos[:, 1] = L * s1 * c2 + l * c1  # (B.4)
        pos[:, 2] = -L * s2  # (B.5)
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 0, 2] = c1 * c2, -c1 * s2, -s1  # (B.2)
        rot[:, 1, 0], rot[:, 1, 1], rot[:, 1, 2] = s1 * c2, -s1 * s2, c1
        rot[:, 2, 0], rot[:, 2, 1] = -s2, -c2
        return pos, rot

    def inverse_kinematics(self, x: np.ndarray, branch: int = 1,
                           tol: float = IK_TOLERANCE) -> np.ndarray:
        """Closed-form inverse kinematics (B.6)-(B.10).

        Branch 1 has ``L c2 = +rho`` (``cos q2 > 0``), branch 2 ``L c2 = -rho``,
        with ``rho = sqrt(x^2 + y^2 - l^2)``; q1 and q2 are paired within a
        branch (docs/theory.md §3.2).

        Parameters
        ----------
        x : array_like, shape (3,)
            Tip position, m.  Reachable points lie on the sphere
            ``|x| = sqrt(L^2 + l^2)`` with ``x^2 + y^2 >= l^2``.
        branch : {1, 2}
            Solution (B.9) or (B.10).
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
        L, l = self.L, self.l
        r2 = px * px + py * py  # = l^2 + L^2 c2^2 (B.6)
        if r2 < (l - tol) ** 2:
            raise InputError(f"x: {[px, py, pz]} is unreachable for the simulation arm "
                             f"(x^2 + y^2 = {r2:.6g} m^2 < l^2 = {l * l:.6g} m^2)")
        rho = math.sqrt(max(r2 - l * l, 0.0))  # |L c2| (B.7)
        sign = 1.0 if branch == 1 else -1.0
        # (B.8)-(B.10): s1 = (-x l + y L c2)/(x^2+y^2), c1 = (x L c2 + y l)/(x^2+y^2)
        q1 = math.atan2((-px * l + sign * py * rho) / r2, (sign * px * rho + py * l) / r2)
        q2 = math.atan2(-pz / L, sign * rho / L)
        q = np.array([q1, q2])
        err = float(np.linalg.norm(self.forward_kinematics(q) - np.array([px, py, pz])))
        if not err <= tol:
            raise InputError(f"x: {[px, py, pz]} is not on the simulation arm's workspace "
                             f"(sphere of radius {self.workspace_radius:.6g} m): the closest "
                             f"solution misses it by {err:.3g} m > tol = {tol:g} m")
        return q

    def branch_of(self, q: np.ndarray) -> int:
        """1 if ``cos q2 >= 0`` (``L c2 = +rho``, (B.9)), else 2 ((B.10))."""
        q = as_vector(q, 2, "q")
        return 1 if math.cos(q[1]) >= 0.0 else 2

    # ------------------------------------------------------------------
    # dynamics
    # ------------------------------------------------------------------
    def _mass_terms(self, q2: float):
        """m11, m12, m22 of (B.16) and their q2-derivatives."""
        c2, s2 = math.cos(q2), math.sin(q2)
        a = self.L - self.l2cx
        b = self.l2cy
        m2, l = self.m2, self.l
        rho2 = a * c2 + b * s2  # distance term of the link-2 c.o.g. (B.16)
        drho2 = -a * s2 + b * c2
        m11 = (self.m1 * self.l1cz ** 2 + self.I1yy + m2 * (l * l + rho2 * rho2)
               + self.I2xx * s2 * s2 + self.I2yy * c2 * c2 + 2.0 * self.I2xy * s2 * c2)
        m12 = m2 * l * (a * s2 - b * c2) - self.I2xz * s2 - self.I2yz * c2
        m22 = m2 * (a * a + b * b) + self.I2zz
        dm11 = (2.0 * m2 * rho2 * drho2 + 2.0 * (self.I2xx - self.I2yy) * s2 * c2
                + 2.0 * self.I2xy * (c2 * c2 - s2 * s2))
        dm12 = m2 * l * (a * c2 + b * s2) - self.I2xz * c2 + self.I2yz * s2
        return m11, m12, m22, dm11, dm12

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Link inertia (B.16) in its simplified form, shape (2, 2), kg m^2.

        ``m11 = m1 l1cz^2 + I1yy + m2 (l^2 + rho2^2) + I2xx s2^2 + I2yy c2^2
        + (I2xy + I2yx) s2 c2`` with ``rho2 = (L - l2cx) c2 + l2cy s2``;
        ``m12 = m2 l [(L - l2cx) s2 - l2cy c2] - I2xz s2 - I2yz c2``;
        ``m22 = m2 [(L - l2cx)^2 + l2cy^2] + I2zz``.
        """
        q = as_vector(q, 2, "q")
        m11, m12, m22, _, _ = self._mass_terms(q[1])
        return np.array([[m11, m12], [m12, m22]])

    def mass_matrix_derivatives(self, q: np.ndarray) -> np.ndarray:
        """``dM[i] = dM/dq_i`` of (B.16), shape (2, 2, 2); M depends on q2 only."""
        q = as_vector(q, 2, "q")
        _, _, _, dm11, dm12 = self._mass_terms(q[1])
        dM = np.zeros((2, 2, 2))
        dM[1] = [[dm11, dm12], [dm12, 0.0]]
        return dM

    def christoffel_symbols(self, q: np.ndarray) -> np.ndarray:
        """Christoffel symbols (B.17), ``c[i, j, k]`` (indices 0-based), kg m^2/rad.

        ``c112 = 1/2 [m2((L - l2cx)^2 - l2cy^2) + I2yy - I2xx] sin 2q2
        - [m2 l2cy (L - l2cx) + 1/2 (I2xy + I2yx)] cos 2q2 = -1/2 dm11/dq2``,
        ``c121 = c211 = -c112``, ``c221 = dm12/dq2``; ``c122 = 0`` for a
        symmetric tensor; all others zero.
        """
        q = as_vector(q, 2, "q")
        q2 = q[1]
        a = self.L - self.l2cx
        b = self.l2cy
        m2, l = self.m2, self.l
        s2, c2 = math.sin(q2), math.cos(q2)
        c112 = (0.5 * (m2 * (a * a - b * b) + self.I2yy - self.I2xx) * math.sin(2.0 * q2)
                - (m2 * b * a + self.I2xy) * math.cos(2.0 * q2))
        c221 = self.I2yz * s2 - self.I2xz * c2 + m2 * l * (a * c2 + b * s2)
        c = np.zeros((2, 2, 2))
        c[0, 0, 1] = c112  # c112
        c[0, 1, 0] = -c112  # c121
        c[1, 0, 0] = -c112  # c211
        c[1, 1, 0] = c221  # c221
        return c

    def body_masses(self) -> np.ndarray:
        """``(m1, m2)``, kg (table B.2)."""
        return np.array([self.m1, self.m2])

    def cog_positions(self, q: np.ndarray) -> np.ndarray:
        """Link c.o.g. ``r1 = l1cz z1`` and ``r2 = o2 - l2cx x2 - l2cy y2``, (2, 3), m."""
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        a, b, l = self.L - self.l2cx, self.l2cy, self.l
        return np.array([
            [-self.l1cz * s1, self.l1cz * c1, 0.0],
            [a * c1 * c2 - l * s1 + b * c1 * s2, a * s1 * c2 + l * c1 + b * s1 * s2,
             -a * s2 + b * c2],
        ])

    def cog_jacobians(self, q: np.ndarray) -> np.ndarray:
        """``d r_b/dq``, shape (2, 3, 2), m/rad."""
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        a, b, l, lc = self.L - self.l2cx, self.l2cy, self.l, self.l1cz
        J = np.zeros((2, 3, 2))
        J[0, :, 0] = [-lc * c1, -lc * s1, 0.0]
        J[1, :, 0] = [-a * s1 * c2 - l * c1 - b * s1 * s2, a * c1 * c2 - l * s1 + b * c1 * s2, 0.0]
        J[1, :, 1] = [-a * c1 * s2 + b * c1 * c2, -a * s1 * s2 + b * s1 * c2, -a * c2 - b * s2]
        return J

    def cog_hessians(self, q: np.ndarray) -> np.ndarray:
        """``d^2 r_b/dq_i dq_j``, shape (2, 3, 2, 2), m/rad^2."""
        q1, q2 = as_vector(q, 2, "q")
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        a, b, l, lc = self.L - self.l2cx, self.l2cy, self.l, self.l1cz
        H = np.zeros((2, 3, 2, 2))
        H[0, :, 0, 0] = [lc * s1, -lc * c1, 0.0]
        H[1, :, 0, 0] = [-a * c1 * c2 + l * s1 - b * c1 * s2, -a * s1 * c2 - l * c1 - b * s1 * s2,
                         0.0]
        H[1, :, 0, 1] = [a * s1 * s2 - b * s1 * c2, -a * c1 * s2 + b * c1 * c2, 0.0]
        H[1, :, 1, 0] = H[1, :, 0, 1]
        H[1, :, 1, 1] = [-a * c1 * c2 - b * c1 * s2, -a * s1 * c2 - b * s1 * s2, a * s2 - b * c2]
        return H
