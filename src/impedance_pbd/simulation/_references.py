"""Reference signals for the simulator: Cartesian completion and motor-side references.

The 2-DOF arms reach a 2-D surface of Cartesian space, so a Cartesian
reference is specified along two axes and completed by the kinematics
(docs/theory.md §4.3, option 1): the link reference ``q_d(t)`` follows the specified axes by
Newton continuation from a start configuration (which fixes the IK branch),
and ``x_ref = Lambda(q_d)`` with its derivatives.  The motor-side reference is
``theta_ref = h(q_d) = q_d + K^{-1} g(q_d)`` (4.14) for the link-side error
variants, or ``theta_ref = q_d`` (the literal law with ``Lambda(theta)``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from impedance_pbd.defaults import IK_TOLERANCE
from impedance_pbd.errors import InputError
from impedance_pbd.robots._kernels import gravity, gravity_jacobian, kinematics

if TYPE_CHECKING:
    from impedance_pbd.robots._robot import Robot

__all__ = ["LinkReference", "track_cartesian", "motor_side_reference"]


@dataclass(frozen=True)
class LinkReference:
    """A link-space reference and its Cartesian image.

    Attributes
    ----------
    q, qd, qdd : array, shape (n_samples, 2)
        Link position (rad), velocity, acceleration.
    x, xd, xdd : array, shape (n_samples, 3)
        ``Lambda(q)``, ``J qd``, ``J qdd + Jdot qd`` (m, m/s, m/s^2).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray


@njit(cache=True, fastmath=False)
def _track(arm, prm, target, target_d, target_dd, mask, q0, max_iter, tol, eps):
    n = target.shape[0]
    q = np.empty((n, 2))
    qd = np.empty((n, 2))
    qdd = np.empty((n, 2))
    x = np.empty((n, 3))
    xd = np.empty((n, 3))
    xdd = np.empty((n, 3))
    resid = np.zeros(n)
    q1 = q0[0]
    q2 = q0[1]
    for k in range(n):
        for _ in range(max_iter):
            x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics(arm, prm, q1, q2)
            e0 = mask[0] * (target[k, 0] - x0)
            e1 = mask[1] * (target[k, 1] - x1)
            e2 = mask[2] * (target[k, 2] - x2)
            # normal equations of the masked least-squares step (Newton when square)
            a11 = mask[0] * J00 * J00 + mask[1] * J10 * J10 + mask[2] * J20 * J20
            a12 = mask[0] * J00 * J01 + mask[1] * J10 * J11 + mask[2] * J20 * J21
            a22 = mask[0] * J01 * J01 + mask[1] * J11 * J11 + mask[2] * J21 * J21
            b1 = J00 * e0 + J10 * e1 + J20 * e2
            b2 = J01 * e0 + J11 * e1 + J21 * e2
            det = a11 * a22 - a12 * a12
            if det == 0.0:
                break
            d1 = (a22 * b1 - a12 * b2) / det
            d2 = (a11 * b2 - a12 * b1) / det
            q1 += d1
            q2 += d2
            if abs(d1) + abs(d2) < tol:
                break
        x0, x1, x2, J00, J01, J10, J11, J20, J21 = kinematics(arm, prm, q1, q2)
        resid[k] = np.sqrt((mask[0] * (target[k, 0] - x0)) ** 2
                           + (mask[1] * (target[k, 1] - x1)) ** 2
                           + (mask[2] * (target[k, 2] - x2)) ** 2)
        a11 = mask[0] * J00 * J00 + mask[1] * J10 * J10 + mask[2] * J20 * J20
        a12 = mask[0] * J00 * J01 + mask[1] * J10 * J11 + mask[2] * J20 * J21
        a22 = mask[0] * J01 * J01 + mask[1] * J11 * J11 + mask[2] * J21 * J21
        det = a11 * a22 - a12 * a12
        # velocity: masked least squares of J qd = xd
        c0 = mask[0] * target_d[k, 0]
        c1 = mask[1] * target_d[k, 1]
        c2 = mask[2] * target_d[k, 2]
        b1 = J00 * c0 + J10 * c1 + J20 * c2
        b2 = J01 * c0 + J11 * c1 + J21 * c2
        w1 = (a22 * b1 - a12 * b2) / det
        w2 = (a11 * b2 - a12 * b1) / det
        # Jdot qd by a central difference of J along qd
        p = kinematics(arm, prm, q1 + eps * w1, q2 + eps * w2)
        m = kinematics(arm, prm, q1 - eps * w1, q2 - eps * w2)
        h0 = ((p[3] - m[3]) * w1 + (p[4] - m[4]) * w2) / (2.0 * eps)
        h1 = ((p[5] - m[5]) * w1 + (p[6] - m[6]) * w2) / (2.0 * eps)
        h2 = ((p[7] - m[7]) * w1 + (p[8] - m[8]) * w2) / (2.0 * eps)
        c0 = mask[0] * (target_dd[k, 0] - h0)
        c1 = mask[1] * (target_dd[k, 1] - h1)
        c2 = mask[2] * (target_dd[k, 2] - h2)
        b1 = J00 * c0 + J10 * c1 + J20 * c2
        b2 = J01 * c0 + J11 * c1 + J21 * c2
        a1 = (a22 * b1 - a12 * b2) / det
        a2 = (a11 * b2 - a12 * b1) / det
        q[k, 0] = q1
        q[k, 1] = q2
        qd[k, 0] = w1
        qd[k, 1] = w2
        qdd[k, 0] = a1
        qdd[k, 1] = a2
        x[k, 0] = x0
        x[k, 1] = x1
        x[k, 2] = x2
        xd[k, 0] = J00 * w1 + J01 * w2
        xd[k, 1] = J10 * w1 + J11 * w2
        xd[k, 2] = J20 * w1 + J21 * w2
        xdd[k, 0] = J00 * a1 + J01 * a2 + h0
        xdd[k, 1] = J10 * a1 + J11 * a2 + h1
        xdd[k, 2] = J20 * a1 + J21 * a2 + h2
    return q, qd, qdd, x, xd, xdd, resid


def track_cartesian(robot: Robot, position: np.ndarray, velocity: np.ndarray,
                    acceleration: np.ndarray, axes: Sequence[str], q_start: np.ndarray,
                    tol: float = IK_TOLERANCE) -> LinkReference:
    """Link reference that puts the tip on ``position`` along ``axes``.

    Parameters
    ----------
    robot : Robot
    position, velocity, acceleration : array, shape (n_samples, 3)
        Cartesian reference (m, m/s, m/s^2); only the components in ``axes``
        are used (the others may hold anything).
    axes : sequence of str
        Specified axes (two for an exact solution, three for least squares).
    q_start : array, shape (2,)
        Configuration to start the continuation from (selects the branch), rad.
    tol : float
        Largest accepted residual along ``axes``, m.

    Returns
    -------
    LinkReference

    Raises
    ------
    InputError
        If the reference leaves the workspace (residual above ``tol``).
    """
    from impedance_pbd.control._gains import axis_mask

    mask = np.ascontiguousarray(np.diag(axis_mask(axes)))
    pos = np.ascontiguousarray(position, dtype=np.float64)
    vel = np.ascontiguousarray(velocity, dtype=np.float64)
    acc = np.ascontiguousarray(acceleration, dtype=np.float64)
    q0 = np.ascontiguousarray(q_start, dtype=np.float64)
    q, qd, qdd, x, xd, xdd, resid = _track(
        int(robot.arm_id), robot.kernel_params(), pos, vel, acc, mask, q0, 50, 1e-14, 1e-6)
    bad = np.nonzero(~(resid <= tol))[0]
    if bad.size:
        k = int(bad[0])
        raise InputError(f"reference position at sample {k} ({pos[k].tolist()}) is not "
                         f"reachable along axes {list(axes)} (residual {resid[k]:.3g} m)")
    return LinkReference(q, qd, qdd, x, xd, xdd)


@njit(cache=True, fastmath=False)
def _motor_side(arm, prm, k1, k2, q, qd, qdd, eps):
    n = q.shape[0]
    th = np.empty((n, 2))
    thd = np.empty((n, 2))
    thdd = np.empty((n, 2))
    for k in range(n):
        q1 = q[k, 0]
        q2 = q[k, 1]
        w1 = qd[k, 0]
        w2 = qd[k, 1]
        g1, g2 = gravity(arm, prm, q1, q2)
        G11, G12, G21, G22 = gravity_jacobian(arm, prm, q1, q2)
        p = gravity_jacobian(arm, prm, q1 + eps * w1, q2 + eps * w2)
        m = gravity_jacobian(arm, prm, q1 - eps * w1, q2 - eps * w2)
        dG1 = ((p[0] - m[0]) * w1 + (p[1] - m[1]) * w2) / (2.0 * eps)
        dG2 = ((p[2] - m[2]) * w1 + (p[3] - m[3]) * w2) / (2.0 * eps)
        th[k, 0] = q1 + g1 / k1
        th[k, 1] = q2 + g2 / k2
        thd[k, 0] = w1 + (G11 * w1 + G12 * w2) / k1
        thd[k, 1] = w2 + (G21 * w1 + G22 * w2) / k2
        thdd[k, 0] = qdd[k, 0] + (G11 * qdd[k, 0] + G12 * qdd[k, 1] + dG1) / k1
        thdd[k, 1] = qdd[k, 1] + (G21 * qdd[k, 0] + G22 * qdd[k, 1] + dG2) / k2
    return th, thd, thdd


def motor_side_reference(robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                         offset: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Motor-side reference ``theta_ref = h(q_d)`` (4.14) and its derivatives.

    Compiled twin of :func:`impedance_pbd.control.motor_reference` (tested
    against it).

    Parameters
    ----------
    robot : Robot
    q, qd, qdd : array, shape (n_samples, 2)
        Desired link trajectory (rad, rad/s, rad/s^2).
    offset : bool
        ``True``: ``h(q_d)``; ``False``: ``theta_ref = q_d`` (no elasticity
        correction).

    Returns
    -------
    theta, thetad, thetadd : arrays, shape (n_samples, 2)
    """
    q = np.ascontiguousarray(q, dtype=np.float64)
    qd = np.ascontiguousarray(qd, dtype=np.float64)
    qdd = np.ascontiguousarray(qdd, dtype=np.float64)
    if not offset:
        return q.copy(), qd.copy(), qdd.copy()
    k = np.asarray(robot.joint_stiffness, dtype=np.float64)
    return _motor_side(int(robot.arm_id), robot.kernel_params(), float(k[0]), float(k[1]),
                       q, qd, qdd, 1e-6)
