"""Rotations, quaternions and the F/T sensor's wrench in the base frame (appendix D.1).

Quaternions are ``(qx, qy, qz, qw)`` (ROS order), unit, and rotate vectors of
the child frame into the parent frame: ``v_parent = R(q) v_child``.

Sensor model (README, "Using a real robot's demonstration").  The sensor reads
``F_s`` (N, sensor frame) and ``T_s`` (N m, sensor frame, about its origin).
With ``R_s`` the sensor frame's orientation in the base frame, ``b`` the
sensor's bias (sensor frame), ``m`` the mass of the tool beyond the sensor,
``c`` its centre of mass (sensor frame, m), ``g`` the gravity vector (base
frame, m/s^2) and ``sigma`` the force sign (+1: the sensor reports the force
on the environment, -1: the reaction on the robot, what F/T sensors report),
the force the end-effector exerts on the environment is

    f = sigma R_s (F_s - b) + m g                                   (base frame)

(in free motion ``f = 0``: the reading is ``b - sigma m R_s^T g``), which is
:func:`impedance_pbd.signals.remove_tool_weight` of appendix D.1 with the bias
removed and the weight's direction given by the sign.  The torque about a tool
point ``r`` (sensor frame, m) is ``sigma R_s (T_s - b_T - r x (F_s - b))`` with
the tool weight's moment ``(c - r) x (m R_s^T g)`` removed the same way.
"""

from __future__ import annotations

import numpy as np

from impedance_pbd.errors import InputError

__all__ = ["quat_to_matrix", "matrix_to_quat", "quat_multiply", "quat_normalize", "slerp",
           "compensate_wrench", "estimate_tool", "parse_quaternion"]


def quat_normalize(q: np.ndarray, source: str = "orientation") -> np.ndarray:
    """Unit quaternions with a non-negative ``qw`` (sign fixed per sample).

    Parameters
    ----------
    q : array, shape (n, 4) or (4,)
        ``(qx, qy, qz, qw)``.
    source : str
        Names the data in the message when a quaternion has zero or non-finite norm.

    Returns
    -------
    array, same shape
    """
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = ~(np.isfinite(n) & (n > 1e-9))
    if np.any(bad):
        i = int(np.nonzero(bad.reshape(-1))[0][0])
        raise InputError(f"{source}: quaternion {i} has zero or non-finite norm; expected a "
                         f"unit quaternion qx,qy,qz,qw")
    return q / n


def _continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs so that consecutive quaternions lie in the same hemisphere."""
    q = np.array(q, dtype=float)
    if q.ndim == 2 and len(q) > 1:
        s = np.sign(np.einsum("ij,ij->i", q[1:], q[:-1]))
        s[s == 0] = 1.0
        q[1:] *= np.cumprod(s)[:, None]
    return q


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Parameters
    ----------
    q : array, shape (n, 4) or (4,)
        ``(qx, qy, qz, qw)``, unit.

    Returns
    -------
    array, shape (n, 3, 3) or (3, 3)
    """
    q = np.asarray(q, dtype=float)
    x, y, z, w = (q[..., i] for i in range(4))
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(qx, qy, qz, qw)``, ``qw >= 0``, of rotation matrices.

    Parameters
    ----------
    R : array, shape (n, 3, 3) or (3, 3)

    Returns
    -------
    array, shape (n, 4) or (4,)
    """
    R = np.asarray(R, dtype=float)
    single = R.ndim == 2
    R = R.reshape(-1, 3, 3)
    q = np.empty((R.shape[0], 4))
    tr = np.trace(R, axis1=1, axis2=2)
    # Shepperd's method, all samples at once: from w where the trace is positive, else
    # from the largest diagonal element's axis i (j, k the next two, cyclically)
    w = tr > 0
    if np.any(w):
        m = R[w]
        sw = 2.0 * np.sqrt(1.0 + tr[w])
        q[w] = np.column_stack([(m[:, 2, 1] - m[:, 1, 2]) / sw, (m[:, 0, 2] - m[:, 2, 0]) / sw,
                                (m[:, 1, 0] - m[:, 0, 1]) / sw, 0.25 * sw])
    axis = np.argmax(np.diagonal(R, axis1=1, axis2=2), axis=1)
    for i in range(3):
        sel = ~w & (axis == i)
        if not np.any(sel):
            continue
        m = R[sel]
        j, kk = (i + 1) % 3, (i + 2) % 3
        si = 2.0 * np.sqrt(np.maximum(1e-300, 1.0 + m[:, i, i] - m[:, j, j] - m[:, kk, kk]))
        v = np.empty((m.shape[0], 4))
        v[:, i] = 0.25 * si
        v[:, j] = (m[:, j, i] + m[:, i, j]) / si
        v[:, kk] = (m[:, kk, i] + m[:, i, kk]) / si
        v[:, 3] = (m[:, kk, j] - m[:, j, kk]) / si
        q[sel] = v
    q = quat_normalize(q)
    q[q[:, 3] < 0] *= -1.0
    return q[0] if single else q


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a b`` (apply ``b`` first, then ``a``), broadcasting.

    Parameters
    ----------
    a, b : array, shape (..., 4)
        ``(qx, qy, qz, qw)``.

    Returns
    -------
    array, shape (..., 4)
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ax, ay, az, aw = (a[..., i] for i in range(4))
    bx, by, bz, bw = (b[..., i] for i in range(4))
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def slerp(t_new: np.ndarray, t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of a quaternion series.

    Parameters
    ----------
    t_new : array, shape (m,)
        Query times, s, within ``[t[0], t[-1]]`` (clamped otherwise).
    t : array, shape (n,)
        Strictly increasing sample times, s.
    q : array, shape (n, 4)
        Unit quaternions ``(qx, qy, qz, qw)``.

    Returns
    -------
    array, shape (m, 4)
        Unit quaternions with ``qw >= 0``.
    """
    t = np.asarray(t, dtype=float)
    q = _continuous(quat_normalize(q))
    tn = np.clip(np.asarray(t_new, dtype=float), t[0], t[-1])
    if t.size == 1:
        return np.repeat(q[:1], tn.size, axis=0)
    i = np.clip(np.searchsorted(t, tn, side="right") - 1, 0, t.size - 2)
    u = (tn - t[i]) / (t[i + 1] - t[i])
    q0, q1 = q[i], q[i + 1]
    d = np.clip(np.einsum("ij,ij->i", q0, q1), -1.0, 1.0)
    th = np.arccos(d)
    small = th < 1e-6
    s = np.sin(th)
    s[small] = 1.0
    w0 = np.where(small, 1.0 - u, np.sin((1.0 - u) * th) / s)
    w1 = np.where(small, u, np.sin(u * th) / s)
    out = quat_normalize(w0[:, None] * q0 + w1[:, None] * q1)
    out[out[:, 3] < 0] *= -1.0
    return out


def parse_quaternion(text: str, option: str) -> np.ndarray:
    """A unit quaternion from ``"qx,qy,qz,qw"`` or ``"rpy:R,P,Y"`` (degrees, fixed x-y-z).

    Parameters
    ----------
    text : str
    option : str
        Names the option in the message.

    Returns
    -------
    array, shape (4,)
    """
    s = str(text).strip()
    try:
        if s.lower().startswith("rpy:"):
            r, p, y = (np.radians(float(v)) for v in s[4:].split(","))
            qx = np.array([np.sin(r / 2), 0, 0, np.cos(r / 2)])
            qy = np.array([0, np.sin(p / 2), 0, np.cos(p / 2)])
            qz = np.array([0, 0, np.sin(y / 2), np.cos(y / 2)])
            q = quat_multiply(qz, quat_multiply(qy, qx))
        else:
            q = np.array([float(v) for v in s.split(",")], dtype=float)
            if q.shape != (4,):
                raise ValueError
    except ValueError:
        raise InputError(f"{option}: expected qx,qy,qz,qw or rpy:ROLL,PITCH,YAW (degrees), got "
                         f"{text!r}") from None
    if not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise InputError(f"{option}: expected a unit quaternion qx,qy,qz,qw, got {text!r} "
                         f"(norm {np.linalg.norm(q):.4g})")
    return quat_normalize(q)


def estimate_tool(sensor_force: np.ndarray, rotation: np.ndarray, gravity: np.ndarray,
                  sign: int, mass: float | None = None) -> tuple[float, np.ndarray, float]:
    """Tool mass and sensor bias from free-motion samples (appendix D.1).

    Least squares of ``F_s = b - sign m R_s^T g`` over the samples, for ``b``
    (and ``m`` when it is not given).  The mass is separable from the bias
    only when the sensor's orientation varied: with one orientation the
    weight is folded into the bias (which then removes it exactly for that
    orientation) and ``m`` is returned as 0 unless given.

    Parameters
    ----------
    sensor_force : array, shape (n, 3)
        Free-motion readings, sensor frame, N.
    rotation : array, shape (n, 3, 3)
        Sensor frame in the base frame.
    gravity : array, shape (3,)
        Gravity, base frame, m/s^2.
    sign : {1, -1}
        Force sign (see the module docstring).
    mass : float, optional
        Known tool mass, kg (only the bias is fitted).

    Returns
    -------
    mass : float
        kg.
    bias : array, shape (3,)
        Sensor frame, N.
    spread_deg : float
        Largest angle between the gravity direction seen by the sensor in two
        of the samples, degrees (how well the mass was determined).
    """
    F = np.asarray(sensor_force, dtype=float)
    R = np.asarray(rotation, dtype=float)
    g = np.asarray(gravity, dtype=float)
    gs = -sign * np.einsum("nji,j->ni", R, g)  # -sign R^T g, per sample
    gn = np.linalg.norm(g)
    if gn > 0 and len(gs):
        u = gs / np.linalg.norm(gs, axis=1, keepdims=True)
        spread = float(np.degrees(np.arccos(np.clip(np.min(u @ u.mean(0) /
                                                           np.linalg.norm(u.mean(0))),
                                                    -1, 1)))) * 2.0
    else:
        spread = 0.0
    if mass is not None:
        return float(mass), (F - mass * gs).mean(axis=0), spread
    if spread < 5.0 or gn == 0:
        return 0.0, F.mean(axis=0), spread
    n = F.shape[0]
    A = np.zeros((3 * n, 4))
    A[:, 0] = gs.reshape(-1)
    A[:, 1:] = np.tile(np.eye(3), (n, 1))
    sol, *_ = np.linalg.lstsq(A, F.reshape(-1), rcond=None)
    return float(sol[0]), sol[1:].copy(), spread


def compensate_wrench(sensor_force: np.ndarray, rotation: np.ndarray, sign: int,
                      bias: np.ndarray, mass: float, gravity: np.ndarray,
                      sensor_torque: np.ndarray | None = None,
                      torque_bias: np.ndarray | None = None,
                      tool_point: np.ndarray | None = None,
                      centre_of_mass: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray | None]:
    """Force (and torque) on the environment in the base frame, tool weight and bias removed.

    Parameters
    ----------
    sensor_force : array, shape (n, 3)
        Readings, sensor frame, N.
    rotation : array, shape (n, 3, 3)
        Sensor frame in the base frame (``R_s``).
    sign : {1, -1}
        +1: the sensor reports the force on the environment; -1: the reaction.
    bias : array, shape (3,)
        Sensor-frame force bias, N.
    mass : float
        Tool mass beyond the sensor, kg.
    gravity : array, shape (3,)
        Base frame, m/s^2.
    sensor_torque : array, shape (n, 3), optional
        Torque readings about the sensor origin, sensor frame, N m.
    torque_bias : array, shape (3,), optional
        N m.
    tool_point : array, shape (3,), optional
        Where the force acts (the tool point), sensor frame, m (lever arm of the torque).
    centre_of_mass : array, shape (3,), optional
        The tool's centre of mass, sensor frame, m.

    Returns
    -------
    force : array, shape (n, 3)
        On the environment, base frame, N.
    torque : array, shape (n, 3) or None
        About the tool point, base frame, N m (``None`` without torque readings).
    """
    from impedance_pbd.signals import remove_tool_weight

    F = np.asarray(sensor_force, dtype=float) - np.asarray(bias, dtype=float)
    R = np.asarray(rotation, dtype=float)
    g = np.asarray(gravity, dtype=float)
    gn = float(np.linalg.norm(g))
    if mass != 0.0 and gn > 0:
        # f = sign (R F - R R^T w) with w = -sign m g: appendix D.1's compensation
        f = sign * remove_tool_weight(F, R, tool_weight=mass * gn,
                                      gravity_direction=tuple(-sign * g / gn))
    else:
        f = sign * np.einsum("nij,nj->ni", R, F)
    if sensor_torque is None:
        return f, None
    T = np.asarray(sensor_torque, dtype=float) - np.asarray(
        np.zeros(3) if torque_bias is None else torque_bias, dtype=float)
    r = np.zeros(3) if tool_point is None else np.asarray(tool_point, dtype=float)
    c = np.zeros(3) if centre_of_mass is None else np.asarray(centre_of_mass, dtype=float)
    w_s = -sign * mass * np.einsum("nji,j->ni", R, g)  # the weight's reading, sensor frame
    F_c = F - w_s  # contact part of the reading
    T_c = T - np.cross(c, w_s) - np.cross(r, F_c)  # moment of the weight removed, moved to r
    return f, sign * np.einsum("nij,nj->ni", R, T_c)
