"""Compiled rigid-body dynamics of a serial chain of revolute joints (numba).

The chain is the one Pinocchio parses from a URDF (:class:`UrdfArm`'s reduced
model): per joint its placement in the parent joint's frame (an SE3), its
axis, and the inertia of the body it carries (mass, centre of mass and
rotational inertia about it, in the joint's frame, the fixed bodies already
merged by Pinocchio), plus the end-effector frame's placement in the last
joint's frame.  :func:`chain_from_arm` packs them into one flat float64
array (``CHAIN_STRIDE`` numbers per joint, then the frame and gravity) so
every kernel has one numba specialisation.

The algorithms work with spatial vectors expressed in the base frame at the
base origin (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 2-6),
``[linear; angular]`` as Pinocchio orders them:

* forward kinematics: joint frames ``R_i = R_{i-1} R_pl,i exp(a_i q_i)`` (Rodrigues'
  formula with ``R_pl [a]x`` and ``R_pl [a]x^2`` packed),
  origins ``o_i``, world axes ``z_i``; joint i's motion subspace
  ``S_i = [o_i x z_i; z_i]``;
* RNEA (inverse dynamics): ``v_i = v_{i-1} + S_i qd_i``,
  ``a_i = a_{i-1} + S_i qdd_i + v_i x S_i qd_i`` from ``a_0 = [-g; 0]``,
  ``f_i = I_i a_i + v_i x* I_i v_i``, ``tau_i = S_i . sum_{j >= i} f_j``
  (the link equation (4.1) for n joints: ``tau = M qdd + C qd + g``);
* CRBA: composite inertias ``I^c_i = sum_{j >= i} I_j`` (additive at a common
  origin), ``M_ij = S_j . I^c_i S_i`` (j <= i);
* forward dynamics: ``qdd = M^{-1} (tau - RNEA(q, qd, 0))`` by Cholesky;
* gravity ``g_i = -z_i . (w_i x g)`` with ``w_i = sum_{j>=i} m_j (c_j - o_i)``
  and its exact derivative ``dg_i/dq_k = z_i . (w_i x (z_k x g))`` (k < i),
  ``-z_i . ((z_k x w_k) x g)`` (k >= i), used by ``q_bar(theta)``'s Jacobian
  (docs/theory.md §3.4, §4.8, (5.10)-(5.11));
* the end-effector frame's pose and its 6 x n geometric Jacobian in the base
  axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``).

tests/test_chain.py checks each against Pinocchio to 1e-10 at random states.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from impedance_pbd.errors import InputError

__all__ = ["CHAIN_STRIDE", "chain_from_arm", "chain_fk", "chain_rnea", "chain_crba",
           "chain_gravity", "chain_gravity_jacobian", "chain_jacobian",
           "chain_forward_dynamics", "cholesky_substitute", "ChainDynamics"]

#: Numbers per joint in the packed chain: axis 3, placement rotation 9 (row-major),
#: placement translation 3, mass 1, centre of mass 3, inertia about it 9; then, derived
#: for the forward kinematics, ``R_pl [a]x`` 9, ``R_pl [a]x^2`` 9 and ``R_pl a`` 3.
CHAIN_STRIDE = 49

#: numba options of every kernel: cached, numpy's division semantics (no Python zero
#: checks); IEEE arithmetic except that a multiply-add may fuse into one FMA (the LLVM
#: ``contract`` flag: rounding at 1e-16, no reassociation, NaN/inf kept; ~20 % faster
#: chain kernels, measured).
JIT_OPTIONS: dict[str, Any] = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}
_jit = njit(**JIT_OPTIONS)

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}


def chain_from_arm(arm) -> np.ndarray:
    """Pack a :class:`UrdfArm`'s chain into one flat array for the compiled kernels.

    Parameters
    ----------
    arm : UrdfArm
        A serial chain of revolute joints (each joint's parent the previous one),
        end-effector frame on the last joint.

    Returns
    -------
    ndarray, shape (CHAIN_STRIDE * n + 15,)
        Per joint: axis (3,), placement rotation (3, 3) row-major and translation
        (3,) m in the parent joint's frame, mass kg, centre of mass (3,) m and
        rotational inertia about it (3, 3) kg m^2 in the joint's frame, and the
        rotation's products with the axis (``R_pl [a]x``, ``R_pl [a]x^2`` (3, 3)
        row-major, ``R_pl a`` (3,)) for Rodrigues' formula; then the
        end-effector frame's placement rotation (9) and translation (3) in the
        last joint's frame, and the gravity vector (3,) m/s^2 in the base frame.

    Raises
    ------
    InputError
        If a joint is not revolute or the chain is not serial.
    """
    model = arm.model
    n = arm.dof
    out = np.zeros(CHAIN_STRIDE * n + 15)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind = jm.shortname()
        if kind in _AXES:
            axis = np.array(_AXES[kind])
        elif kind == "JointModelRevoluteUnaligned":
            axis = np.array(jm.extract().axis, dtype=np.float64).ravel()
            axis = axis / np.linalg.norm(axis)
        else:
            raise InputError(f"arm {arm.name!r}: joint {model.names[j]!r} is {kind}; the "
                             f"compiled dynamics handle revolute joints only")
        if int(model.parents[j]) != j - 1:
            raise InputError(f"arm {arm.name!r}: joint {model.names[j]!r} is not on a serial "
                             f"chain")
        pl = model.jointPlacements[j]
        inertia = model.inertias[j]
        o = CHAIN_STRIDE * (j - 1)
        out[o:o + 3] = axis
        out[o + 3:o + 12] = np.asarray(pl.rotation).ravel()
        out[o + 12:o + 15] = np.asarray(pl.translation)
        out[o + 15] = inertia.mass
        out[o + 16:o + 19] = np.asarray(inertia.lever)
        out[o + 19:o + 28] = np.asarray(inertia.inertia).ravel()
        P = np.asarray(pl.rotation, dtype=np.float64)
        ax = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                       [-axis[1], axis[0], 0.0]])
        out[o + 28:o + 37] = (P @ ax).ravel()
        out[o + 37:o + 46] = (P @ ax @ ax).ravel()
        out[o + 46:o + 49] = P @ axis
    frame = model.frames[arm.frame_id]
    if int(frame.parentJoint) != n:
        raise InputError(f"arm {arm.name!r}: the end-effector frame must hang on the last joint")
    o = CHAIN_STRIDE * n
    out[o:o + 9] = np.asarray(frame.placement.rotation).ravel()
    out[o + 9:o + 12] = np.asarray(frame.placement.translation)
    out[o + 12:o + 15] = np.asarray(model.gravity.linear)
    return out


# ----------------------------------------------------------------------------------------
# kernels; work arrays: R (n, 3, 3), o (n, 3), z (n, 3), and the end-effector pose
# ----------------------------------------------------------------------------------------
@_jit
def chain_fk(ch, n, q, R, o, z, xe, Re):
    """World frames of the joints and the end-effector pose, in place.

    ``R[i]`` (3, 3) joint i's frame after its motion, ``o[i]`` (3,) its origin, m,
    ``z[i]`` (3,) its axis in the base frame; ``xe`` (3,) m and ``Re`` (3, 3) the
    end-effector frame.
    """
    sn, cs = np.empty(n), np.empty(n)
    for i in range(n):
        sn[i], cs[i] = np.sin(q[i]), np.cos(q[i])
    chain_fk_sc(ch, n, sn, cs, R, o, z, xe, Re)


@_jit
def shifted_sin_cos(n, s0, c0, q0, q, sn, cs):
    """``sin q``, ``cos q`` (n,) from ``s0 = sin q0``, ``c0 = cos q0`` by angle addition.

    For ``|q - q0| < 0.05`` rad the sine and cosine of the difference come from their
    Taylor series to the 7th/8th power (truncation below 2e-15 relative, far below
    for the simulator's steps of milliradians); otherwise directly.
    """
    for i in range(n):
        d = q[i] - q0[i]
        if abs(d) < 0.05:
            d2 = d * d
            sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)))
            cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)))
            sn[i] = s0[i] * cd + c0[i] * sd
            cs[i] = c0[i] * cd - s0[i] * sd
        else:
            sn[i], cs[i] = np.sin(q[i]), np.cos(q[i])


@_jit
def chain_fk_sc(ch, n, sn, cs, R, o, z, xe, Re):
    """:func:`chain_fk` from the joints' sines ``sn`` and cosines ``cs`` (n,)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    for i in range(n):
        b = CHAIN_STRIDE * i
        t0, t1, t2 = ch[b + 12], ch[b + 13], ch[b + 14]
        # origin: p + R_prev t
        p0, p1, p2 = (p0 + r00 * t0 + r01 * t1 + r02 * t2, p1 + r10 * t0 + r11 * t1 + r12 * t2,
                      p2 + r20 * t0 + r21 * t1 + r22 * t2)
        # world axis R_prev (R_pl a) (unchanged by the joint's own motion)
        ax, ay, az = ch[b + 46], ch[b + 47], ch[b + 48]
        z[i, 0] = r00 * ax + r01 * ay + r02 * az
        z[i, 1] = r10 * ax + r11 * ay + r12 * az
        z[i, 2] = r20 * ax + r21 * ay + r22 * az
        # L = R_pl exp([a]x q) = R_pl + s R_pl [a]x + (1 - c) R_pl [a]x^2 (Rodrigues)
        s, v = sn[i], 1.0 - cs[i]
        l00 = ch[b + 3] + s * ch[b + 28] + v * ch[b + 37]
        l01 = ch[b + 4] + s * ch[b + 29] + v * ch[b + 38]
        l02 = ch[b + 5] + s * ch[b + 30] + v * ch[b + 39]
        l10 = ch[b + 6] + s * ch[b + 31] + v * ch[b + 40]
        l11 = ch[b + 7] + s * ch[b + 32] + v * ch[b + 41]
        l12 = ch[b + 8] + s * ch[b + 33] + v * ch[b + 42]
        l20 = ch[b + 9] + s * ch[b + 34] + v * ch[b + 43]
        l21 = ch[b + 10] + s * ch[b + 35] + v * ch[b + 44]
        l22 = ch[b + 11] + s * ch[b + 36] + v * ch[b + 45]
        # R = R_prev L
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
            r00 * l00 + r01 * l10 + r02 * l20, r00 * l01 + r01 * l11 + r02 * l21,
            r00 * l02 + r01 * l12 + r02 * l22,
            r10 * l00 + r11 * l10 + r12 * l20, r10 * l01 + r11 * l11 + r12 * l21,
            r10 * l02 + r11 * l12 + r12 * l22,
            r20 * l00 + r21 * l10 + r22 * l20, r20 * l01 + r21 * l11 + r22 * l21,
            r20 * l02 + r21 * l12 + r22 * l22)
        R[i, 0, 0], R[i, 0, 1], R[i, 0, 2] = r00, r01, r02
        R[i, 1, 0], R[i, 1, 1], R[i, 1, 2] = r10, r11, r12
        R[i, 2, 0], R[i, 2, 1], R[i, 2, 2] = r20, r21, r22
        o[i, 0], o[i, 1], o[i, 2] = p0, p1, p2
    b = CHAIN_STRIDE * n
    t0, t1, t2 = ch[b + 9], ch[b + 10], ch[b + 11]
    xe[0] = p0 + r00 * t0 + r01 * t1 + r02 * t2
    xe[1] = p1 + r10 * t0 + r11 * t1 + r12 * t2
    xe[2] = p2 + r20 * t0 + r21 * t1 + r22 * t2
    for r in range(3):
        for col in range(3):
            Re[r, col] = (R[n - 1, r, 0] * ch[b + col] + R[n - 1, r, 1] * ch[b + 3 + col]
                          + R[n - 1, r, 2] * ch[b + 6 + col])


@_jit
def _body_inertias(ch, n, R, o, I6):
    """Spatial inertias at the base origin, ``I6[i] = [m, h (3), I_O (3x3 row-major)]``.

    ``h = m c`` (kg m), ``I_O = I_c + m (|c|^2 1 - c c^T)`` about the base origin (kg m^2),
    all in base axes.
    """
    for i in range(n):
        b = CHAIN_STRIDE * i
        m = ch[b + 15]
        cl0, cl1, cl2 = ch[b + 16], ch[b + 17], ch[b + 18]
        c0 = o[i, 0] + R[i, 0, 0] * cl0 + R[i, 0, 1] * cl1 + R[i, 0, 2] * cl2
        c1 = o[i, 1] + R[i, 1, 0] * cl0 + R[i, 1, 1] * cl1 + R[i, 1, 2] * cl2
        c2 = o[i, 2] + R[i, 2, 0] * cl0 + R[i, 2, 1] * cl1 + R[i, 2, 2] * cl2
        I6[i, 0] = m
        I6[i, 1], I6[i, 2], I6[i, 3] = m * c0, m * c1, m * c2
        r00, r01, r02 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
        r10, r11, r12 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
        r20, r21, r22 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
        j00, j01, j02 = ch[b + 19], ch[b + 20], ch[b + 21]
        j11, j12, j22 = ch[b + 23], ch[b + 24], ch[b + 27]  # I_c symmetric
        # T = R I_c
        t00 = r00 * j00 + r01 * j01 + r02 * j02
        t01 = r00 * j01 + r01 * j11 + r02 * j12
        t02 = r00 * j02 + r01 * j12 + r02 * j22
        t10 = r10 * j00 + r11 * j01 + r12 * j02
        t11 = r10 * j01 + r11 * j11 + r12 * j12
        t12 = r10 * j02 + r11 * j12 + r12 * j22
        t20 = r20 * j00 + r21 * j01 + r22 * j02
        t21 = r20 * j01 + r21 * j11 + r22 * j12
        t22 = r20 * j02 + r21 * j12 + r22 * j22
        # I_O = T R^T + m (|c|^2 1 - c c^T), symmetric
        mc0, mc1, mc2 = m * c0, m * c1, m * c2
        a00 = t00 * r00 + t01 * r01 + t02 * r02 + mc1 * c1 + mc2 * c2
        a01 = t00 * r10 + t01 * r11 + t02 * r12 - mc0 * c1
        a02 = t00 * r20 + t01 * r21 + t02 * r22 - mc0 * c2
        a11 = t10 * r10 + t11 * r11 + t12 * r12 + mc0 * c0 + mc2 * c2
        a12 = t10 * r20 + t11 * r21 + t12 * r22 - mc1 * c2
        a22 = t20 * r20 + t21 * r21 + t22 * r22 + mc0 * c0 + mc1 * c1
        I6[i, 4], I6[i, 5], I6[i, 6] = a00, a01, a02
        I6[i, 7], I6[i, 8], I6[i, 9] = a01, a11, a12
        I6[i, 10], I6[i, 11], I6[i, 12] = a02, a12, a22


@_jit
def _body_masses(ch, n, R, o, I6):
    """Only ``m`` and ``h = m c`` of :func:`_body_inertias` (enough for gravity)."""
    for i in range(n):
        b = CHAIN_STRIDE * i
        m = ch[b + 15]
        cl0, cl1, cl2 = ch[b + 16], ch[b + 17], ch[b + 18]
        I6[i, 0] = m
        I6[i, 1] = m * (o[i, 0] + R[i, 0, 0] * cl0 + R[i, 0, 1] * cl1 + R[i, 0, 2] * cl2)
        I6[i, 2] = m * (o[i, 1] + R[i, 1, 0] * cl0 + R[i, 1, 1] * cl1 + R[i, 1, 2] * cl2)
        I6[i, 3] = m * (o[i, 2] + R[i, 2, 0] * cl0 + R[i, 2, 1] * cl1 + R[i, 2, 2] * cl2)


@_jit
def _inertia_times(I6, i, v0, v1, v2, w0, w1, w2):
    """Spatial inertia ``I6[i]`` times the motion ``[v; w]``: (force, moment)."""
    m, h0, h1, h2 = I6[i, 0], I6[i, 1], I6[i, 2], I6[i, 3]
    # lin = m v - h x w ; ang = h x v + I_O w
    f0 = m * v0 - (h1 * w2 - h2 * w1)
    f1 = m * v1 - (h2 * w0 - h0 * w2)
    f2 = m * v2 - (h0 * w1 - h1 * w0)
    n0 = h1 * v2 - h2 * v1 + I6[i, 4] * w0 + I6[i, 5] * w1 + I6[i, 6] * w2
    n1 = h2 * v0 - h0 * v2 + I6[i, 7] * w0 + I6[i, 8] * w1 + I6[i, 9] * w2
    n2 = h0 * v1 - h1 * v0 + I6[i, 10] * w0 + I6[i, 11] * w1 + I6[i, 12] * w2
    return f0, f1, f2, n0, n1, n2


@_jit
def chain_rnea(ch, n, o, z, I6, qd, qdd, gscale, tau, fbuf):
    """Inverse dynamics ``tau = M qdd + C qd + gscale g`` (RNEA), after :func:`chain_fk`
    and :func:`_body_inertias`; ``fbuf`` (n, 6) is work space."""
    b = CHAIN_STRIDE * n
    v0 = v1 = v2 = w0 = w1 = w2 = 0.0
    a0 = -gscale * ch[b + 12]
    a1 = -gscale * ch[b + 13]
    a2 = -gscale * ch[b + 14]
    al0 = al1 = al2 = 0.0
    for i in range(n):
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        ox, oy, oz = o[i, 0], o[i, 1], o[i, 2]
        s0, s1, s2 = oy * zz - oz * zy, oz * zx - ox * zz, ox * zy - oy * zx  # o x z
        d = qd[i]
        v0, v1, v2 = v0 + s0 * d, v1 + s1 * d, v2 + s2 * d
        w0, w1, w2 = w0 + zx * d, w1 + zy * d, w2 + zz * d
        # v_i x (S qd): (w x sv + v x sw, w x sw)
        sv0, sv1, sv2, sw0, sw1, sw2 = s0 * d, s1 * d, s2 * d, zx * d, zy * d, zz * d
        c0 = w1 * sv2 - w2 * sv1 + v1 * sw2 - v2 * sw1
        c1 = w2 * sv0 - w0 * sv2 + v2 * sw0 - v0 * sw2
        c2 = w0 * sv1 - w1 * sv0 + v0 * sw1 - v1 * sw0
        c3 = w1 * sw2 - w2 * sw1
        c4 = w2 * sw0 - w0 * sw2
        c5 = w0 * sw1 - w1 * sw0
        dd = qdd[i]
        a0, a1, a2 = a0 + s0 * dd + c0, a1 + s1 * dd + c1, a2 + s2 * dd + c2
        al0, al1, al2 = al0 + zx * dd + c3, al1 + zy * dd + c4, al2 + zz * dd + c5
        f0, f1, f2, n0, n1, n2 = _inertia_times(I6, i, a0, a1, a2, al0, al1, al2)
        h0, h1, h2, l0, l1, l2 = _inertia_times(I6, i, v0, v1, v2, w0, w1, w2)
        # v x* (h, l) = (w x h, w x l + v x h)
        fbuf[i, 0] = f0 + w1 * h2 - w2 * h1
        fbuf[i, 1] = f1 + w2 * h0 - w0 * h2
        fbuf[i, 2] = f2 + w0 * h1 - w1 * h0
        fbuf[i, 3] = n0 + w1 * l2 - w2 * l1 + v1 * h2 - v2 * h1
        fbuf[i, 4] = n1 + w2 * l0 - w0 * l2 + v2 * h0 - v0 * h2
        fbuf[i, 5] = n2 + w0 * l1 - w1 * l0 + v0 * h1 - v1 * h0
    F0 = F1 = F2 = N0 = N1 = N2 = 0.0
    for i in range(n - 1, -1, -1):
        F0 += fbuf[i, 0]
        F1 += fbuf[i, 1]
        F2 += fbuf[i, 2]
        N0 += fbuf[i, 3]
        N1 += fbuf[i, 4]
        N2 += fbuf[i, 5]
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        ox, oy, oz = o[i, 0], o[i, 1], o[i, 2]
        s0, s1, s2 = oy * zz - oz * zy, oz * zx - ox * zz, ox * zy - oy * zx
        tau[i] = s0 * F0 + s1 * F1 + s2 * F2 + zx * N0 + zy * N1 + zz * N2


@_jit
def chain_crba(n, o, z, I6, M, Ic):
    """Joint-space inertia ``M`` (n, n) by the composite-rigid-body algorithm, in place;
    ``Ic`` (n, 13) is work space."""
    for k in range(13):
        Ic[n - 1, k] = I6[n - 1, k]
    for i in range(n - 2, -1, -1):
        for k in range(13):
            Ic[i, k] = Ic[i + 1, k] + I6[i, k]
    for i in range(n):
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        ox, oy, oz = o[i, 0], o[i, 1], o[i, 2]
        s0, s1, s2 = oy * zz - oz * zy, oz * zx - ox * zz, ox * zy - oy * zx
        f0, f1, f2, n0, n1, n2 = _inertia_times(Ic, i, s0, s1, s2, zx, zy, zz)
        for j in range(i + 1):
            zx, zy, zz = z[j, 0], z[j, 1], z[j, 2]
            ox, oy, oz = o[j, 0], o[j, 1], o[j, 2]
            t0, t1, t2 = oy * zz - oz * zy, oz * zx - ox * zz, ox * zy - oy * zx
            val = t0 * f0 + t1 * f1 + t2 * f2 + zx * n0 + zy * n1 + zz * n2
            M[i, j] = val
            M[j, i] = val


@_jit
def cholesky_substitute(n, L, b, x):
    """``x = (L L^T)^{-1} b`` (n,) by forward and back substitution with the lower
    Cholesky factor ``L[:n, :n]`` (its upper triangle unused); ``b`` may be ``x``."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@_jit
def _cholesky_solve(n, M, b, x):
    """Solve ``M x = b`` for symmetric positive-definite ``M`` (overwritten by its factor)."""
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        d = np.sqrt(s)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    cholesky_substitute(n, M, b, x)


@_jit
def chain_gravity(ch, n, o, z, I6, g, w):
    """Gravity torque ``g(q)`` (n,) N m in place, after the kinematics; ``w`` (n, 3)
    receives ``w_i = sum_{j>=i} m_j (c_j - o_i)``, kg m."""
    b = CHAIN_STRIDE * n
    gx, gy, gz = ch[b + 12], ch[b + 13], ch[b + 14]
    Ms = H0 = H1 = H2 = 0.0
    for i in range(n - 1, -1, -1):
        Ms += I6[i, 0]
        H0 += I6[i, 1]
        H1 += I6[i, 2]
        H2 += I6[i, 3]
        w0, w1, w2 = H0 - Ms * o[i, 0], H1 - Ms * o[i, 1], H2 - Ms * o[i, 2]
        w[i, 0], w[i, 1], w[i, 2] = w0, w1, w2
        c0, c1, c2 = w1 * gz - w2 * gy, w2 * gx - w0 * gz, w0 * gy - w1 * gx
        g[i] = -(z[i, 0] * c0 + z[i, 1] * c1 + z[i, 2] * c2)


@_jit
def chain_gravity_jacobian(ch, n, z, w, G):
    """``G[i, k] = dg_i/dq_k`` (n, n) N m/rad in place, from :func:`chain_gravity`'s ``w``."""
    b = CHAIN_STRIDE * n
    gx, gy, gz = ch[b + 12], ch[b + 13], ch[b + 14]
    for k in range(n):
        zx, zy, zz = z[k, 0], z[k, 1], z[k, 2]
        # u = z_k x g ; r = z_k x w_k
        u0, u1, u2 = zy * gz - zz * gy, zz * gx - zx * gz, zx * gy - zy * gx
        r0 = zy * w[k, 2] - zz * w[k, 1]
        r1 = zz * w[k, 0] - zx * w[k, 2]
        r2 = zx * w[k, 1] - zy * w[k, 0]
        rg0, rg1, rg2 = r1 * gz - r2 * gy, r2 * gx - r0 * gz, r0 * gy - r1 * gx
        for i in range(n):
            if k < i:
                a0 = w[i, 1] * u2 - w[i, 2] * u1
                a1 = w[i, 2] * u0 - w[i, 0] * u2
                a2 = w[i, 0] * u1 - w[i, 1] * u0
                G[i, k] = z[i, 0] * a0 + z[i, 1] * a1 + z[i, 2] * a2
            else:
                G[i, k] = -(z[i, 0] * rg0 + z[i, 1] * rg1 + z[i, 2] * rg2)


@_jit
def _s6_mv(P, i, x0, x1, x2, x3, x4, x5):
    """``P[i] x`` (6 scalars) for the symmetric 6 x 6 ``P[i]`` packed as its upper
    triangle row by row (21 numbers)."""
    y0 = (P[i, 0] * x0 + P[i, 1] * x1 + P[i, 2] * x2
          + P[i, 3] * x3 + P[i, 4] * x4 + P[i, 5] * x5)
    y1 = (P[i, 1] * x0 + P[i, 6] * x1 + P[i, 7] * x2
          + P[i, 8] * x3 + P[i, 9] * x4 + P[i, 10] * x5)
    y2 = (P[i, 2] * x0 + P[i, 7] * x1 + P[i, 11] * x2
          + P[i, 12] * x3 + P[i, 13] * x4 + P[i, 14] * x5)
    y3 = (P[i, 3] * x0 + P[i, 8] * x1 + P[i, 12] * x2
          + P[i, 15] * x3 + P[i, 16] * x4 + P[i, 17] * x5)
    y4 = (P[i, 4] * x0 + P[i, 9] * x1 + P[i, 13] * x2
          + P[i, 16] * x3 + P[i, 18] * x4 + P[i, 19] * x5)
    y5 = (P[i, 5] * x0 + P[i, 10] * x1 + P[i, 14] * x2
          + P[i, 17] * x3 + P[i, 19] * x4 + P[i, 20] * x5)
    return y0, y1, y2, y3, y4, y5


@_jit
def chain_aba(ch, n, o, z, I6, qd, tau, qdd, IA, pA, cb, U, du):
    """Forward dynamics ``qdd = M^{-1} (tau - C qd - g)`` (n,) by the articulated-body
    algorithm in base coordinates (no frame transforms), in place, after the kinematics.

    Featherstone (2008) §7.3 with every spatial quantity at the base origin: the
    articulated inertias are symmetric, kept packed (:func:`_s6_mv`), and each 6-vector
    is six scalars (no small-array products).  Work space: ``IA`` (n, 21), ``pA``,
    ``cb``, ``U`` (n, 6), ``du`` (n, 2).
    """
    b = CHAIN_STRIDE * n
    v0 = v1 = v2 = w0 = w1 = w2 = 0.0
    for i in range(n):
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        ox, oy, oz = o[i, 0], o[i, 1], o[i, 2]
        s0, s1, s2 = oy * zz - oz * zy, oz * zx - ox * zz, ox * zy - oy * zx
        d = qd[i]
        v0, v1, v2 = v0 + s0 * d, v1 + s1 * d, v2 + s2 * d
        w0, w1, w2 = w0 + zx * d, w1 + zy * d, w2 + zz * d
        sv0, sv1, sv2, sw0, sw1, sw2 = s0 * d, s1 * d, s2 * d, zx * d, zy * d, zz * d
        # velocity-product acceleration c_i = v_i x (S_i qd_i)
        cb[i, 0] = w1 * sv2 - w2 * sv1 + v1 * sw2 - v2 * sw1
        cb[i, 1] = w2 * sv0 - w0 * sv2 + v2 * sw0 - v0 * sw2
        cb[i, 2] = w0 * sv1 - w1 * sv0 + v0 * sw1 - v1 * sw0
        cb[i, 3] = w1 * sw2 - w2 * sw1
        cb[i, 4] = w2 * sw0 - w0 * sw2
        cb[i, 5] = w0 * sw1 - w1 * sw0
        # bias force p_i = v_i x* I_i v_i
        h0, h1, h2, l0, l1, l2 = _inertia_times(I6, i, v0, v1, v2, w0, w1, w2)
        pA[i, 0] = w1 * h2 - w2 * h1
        pA[i, 1] = w2 * h0 - w0 * h2
        pA[i, 2] = w0 * h1 - w1 * h0
        pA[i, 3] = w1 * l2 - w2 * l1 + v1 * h2 - v2 * h1
        pA[i, 4] = w2 * l0 - w0 * l2 + v2 * h0 - v0 * h2
        pA[i, 5] = w0 * l1 - w1 * l0 + v0 * h1 - v1 * h0
    # the last body's articulated inertia is its rigid-body inertia
    # [[m 1, -[h]x], [[h]x, I_O]], packed; the others' are written by their child
    i = n - 1
    m, hx, hy, hz = I6[i, 0], I6[i, 1], I6[i, 2], I6[i, 3]
    IA[i, 0], IA[i, 1], IA[i, 2], IA[i, 3], IA[i, 4], IA[i, 5] = m, 0.0, 0.0, 0.0, hz, -hy
    IA[i, 6], IA[i, 7], IA[i, 8], IA[i, 9], IA[i, 10] = m, 0.0, -hz, 0.0, hx
    IA[i, 11], IA[i, 12], IA[i, 13], IA[i, 14] = m, hy, -hx, 0.0
    IA[i, 15], IA[i, 16], IA[i, 17] = I6[i, 4], I6[i, 5], I6[i, 6]
    IA[i, 18], IA[i, 19], IA[i, 20] = I6[i, 8], I6[i, 9], I6[i, 12]
    for i in range(n - 1, -1, -1):
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        ox, oy, oz = o[i, 0], o[i, 1], o[i, 2]
        s0, s1, s2 = oy * zz - oz * zy, oz * zx - ox * zz, ox * zy - oy * zx
        u0, u1, u2, u3, u4, u5 = _s6_mv(IA, i, s0, s1, s2, zx, zy, zz)  # U = IA S
        U[i, 0], U[i, 1], U[i, 2], U[i, 3], U[i, 4], U[i, 5] = u0, u1, u2, u3, u4, u5
        dinv = 1.0 / (s0 * u0 + s1 * u1 + s2 * u2 + zx * u3 + zy * u4 + zz * u5)
        uu = tau[i] - (s0 * pA[i, 0] + s1 * pA[i, 1] + s2 * pA[i, 2] + zx * pA[i, 3]
                       + zy * pA[i, 4] + zz * pA[i, 5])
        du[i, 0], du[i, 1] = dinv, uu
        if i > 0:
            e0, e1, e2, e3, e4, e5 = u0 * dinv, u1 * dinv, u2 * dinv, u3 * dinv, u4 * dinv, \
                u5 * dinv
            c0, c1, c2, c3, c4, c5 = cb[i, 0], cb[i, 1], cb[i, 2], cb[i, 3], cb[i, 4], cb[i, 5]
            # p_{i-1} += p_i + IA^a_i c_i + U_i u_i / d_i, IA^a_i = IA_i - U_i U_i^T / d_i
            y0, y1, y2, y3, y4, y5 = _s6_mv(IA, i, c0, c1, c2, c3, c4, c5)
            r = uu - (u0 * c0 + u1 * c1 + u2 * c2 + u3 * c3 + u4 * c4 + u5 * c5)
            pA[i - 1, 0] += pA[i, 0] + y0 + e0 * r
            pA[i - 1, 1] += pA[i, 1] + y1 + e1 * r
            pA[i - 1, 2] += pA[i, 2] + y2 + e2 * r
            pA[i - 1, 3] += pA[i, 3] + y3 + e3 * r
            pA[i - 1, 4] += pA[i, 4] + y4 + e4 * r
            pA[i - 1, 5] += pA[i, 5] + y5 + e5 * r
            # IA_{i-1} = rigid inertia of body i-1 + IA^a_i (upper triangle)
            j = i - 1
            m, hx, hy, hz = I6[j, 0], I6[j, 1], I6[j, 2], I6[j, 3]
            IA[j, 0] = m + IA[i, 0] - u0 * e0
            IA[j, 1] = IA[i, 1] - u0 * e1
            IA[j, 2] = IA[i, 2] - u0 * e2
            IA[j, 3] = IA[i, 3] - u0 * e3
            IA[j, 4] = hz + IA[i, 4] - u0 * e4
            IA[j, 5] = IA[i, 5] - u0 * e5 - hy
            IA[j, 6] = m + IA[i, 6] - u1 * e1
            IA[j, 7] = IA[i, 7] - u1 * e2
            IA[j, 8] = IA[i, 8] - u1 * e3 - hz
            IA[j, 9] = IA[i, 9] - u1 * e4
            IA[j, 10] = hx + IA[i, 10] - u1 * e5
            IA[j, 11] = m + IA[i, 11] - u2 * e2
            IA[j, 12] = hy + IA[i, 12] - u2 * e3
            IA[j, 13] = IA[i, 13] - u2 * e4 - hx
            IA[j, 14] = IA[i, 14] - u2 * e5
            IA[j, 15] = I6[j, 4] + IA[i, 15] - u3 * e3
            IA[j, 16] = I6[j, 5] + IA[i, 16] - u3 * e4
            IA[j, 17] = I6[j, 6] + IA[i, 17] - u3 * e5
            IA[j, 18] = I6[j, 8] + IA[i, 18] - u4 * e4
            IA[j, 19] = I6[j, 9] + IA[i, 19] - u4 * e5
            IA[j, 20] = I6[j, 12] + IA[i, 20] - u5 * e5
    a0, a1, a2 = -ch[b + 12], -ch[b + 13], -ch[b + 14]
    a3 = a4 = a5 = 0.0
    for i in range(n):
        a0, a1, a2 = a0 + cb[i, 0], a1 + cb[i, 1], a2 + cb[i, 2]
        a3, a4, a5 = a3 + cb[i, 3], a4 + cb[i, 4], a5 + cb[i, 5]
        acc = (du[i, 1] - (U[i, 0] * a0 + U[i, 1] * a1 + U[i, 2] * a2 + U[i, 3] * a3
                           + U[i, 4] * a4 + U[i, 5] * a5)) * du[i, 0]
        qdd[i] = acc
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        ox, oy, oz = o[i, 0], o[i, 1], o[i, 2]
        a0 += (oy * zz - oz * zy) * acc
        a1 += (oz * zx - ox * zz) * acc
        a2 += (ox * zy - oy * zx) * acc
        a3, a4, a5 = a3 + zx * acc, a4 + zy * acc, a5 + zz * acc


@_jit
def chain_jacobian(n, o, z, xe, J):
    """Geometric Jacobian (6, n) of the end-effector frame in base axes, in place."""
    for i in range(n):
        d0, d1, d2 = xe[0] - o[i, 0], xe[1] - o[i, 1], xe[2] - o[i, 2]
        J[0, i] = z[i, 1] * d2 - z[i, 2] * d1
        J[1, i] = z[i, 2] * d0 - z[i, 0] * d2
        J[2, i] = z[i, 0] * d1 - z[i, 1] * d0
        J[3, i], J[4, i], J[5, i] = z[i, 0], z[i, 1], z[i, 2]


@_jit
def chain_forward_dynamics(ch, n, q, qd, tau, qdd):
    """``qdd = M^{-1} (tau - C qd - g)`` (n,) rad/s^2 in place (CRBA, RNEA, Cholesky)."""
    R = np.empty((n, 3, 3))
    o = np.empty((n, 3))
    z = np.empty((n, 3))
    xe = np.empty(3)
    Re = np.empty((3, 3))
    I6 = np.empty((n, 13))
    Ic = np.empty((n, 13))
    M = np.empty((n, n))
    fb = np.empty((n, 6))
    h = np.empty(n)
    zero = np.zeros(n)
    chain_fk(ch, n, q, R, o, z, xe, Re)
    _body_inertias(ch, n, R, o, I6)
    chain_rnea(ch, n, o, z, I6, qd, zero, 1.0, h, fb)
    chain_crba(n, o, z, I6, M, Ic)
    for i in range(n):
        h[i] = tau[i] - h[i]
    _cholesky_solve(n, M, h, qdd)


class ChainDynamics:
    """The compiled chain of an arm with a numpy interface (for checks and tools).

    Parameters
    ----------
    arm : UrdfArm
        A serial chain of revolute joints.

    Notes
    -----
    Each method takes ``q`` (n,) rad (and ``qd`` rad/s, ``qdd`` rad/s^2, ``tau``
    N m, each (n,)) and returns new arrays, like :class:`UrdfArm`'s Pinocchio
    methods, which they reproduce to round-off.
    """

    def __init__(self, arm):
        self.chain = chain_from_arm(arm)
        self.n = arm.dof

    def _kin(self, q):
        n = self.n
        R, o, z = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
        xe, Re = np.empty(3), np.empty((3, 3))
        chain_fk(self.chain, n, np.ascontiguousarray(q, dtype=np.float64), R, o, z, xe, Re)
        I6 = np.empty((n, 13))
        _body_inertias(self.chain, n, R, o, I6)
        return R, o, z, xe, Re, I6

    def pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position (3,) m and rotation (3, 3)."""
        _, _, _, xe, Re, _ = self._kin(q)
        return xe, Re

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian (6, n) of the end-effector frame, base axes."""
        _, o, z, xe, _, _ = self._kin(q)
        J = np.empty((6, self.n))
        chain_jacobian(self.n, o, z, xe, J)
        return J

    def rnea(self, q, qd, qdd) -> np.ndarray:
        """``M qdd + C qd + g`` (n,), N m."""
        _, o, z, _, _, I6 = self._kin(q)
        tau = np.empty(self.n)
        chain_rnea(self.chain, self.n, o, z, I6, np.asarray(qd, dtype=np.float64),
                   np.asarray(qdd, dtype=np.float64), 1.0, tau, np.empty((self.n, 6)))
        return tau

    def mass_matrix(self, q) -> np.ndarray:
        """``M(q)`` (n, n), kg m^2."""
        _, o, z, _, _, I6 = self._kin(q)
        M = np.empty((self.n, self.n))
        chain_crba(self.n, o, z, I6, M, np.empty((self.n, 13)))
        return M

    def gravity(self, q) -> np.ndarray:
        """``g(q)`` (n,), N m."""
        _, o, z, _, _, I6 = self._kin(q)
        g = np.empty(self.n)
        chain_gravity(self.chain, self.n, o, z, I6, g, np.empty((self.n, 3)))
        return g

    def gravity_jacobian(self, q) -> np.ndarray:
        """``dg/dq`` (n, n), N m/rad."""
        _, o, z, _, _, I6 = self._kin(q)
        w = np.empty((self.n, 3))
        chain_gravity(self.chain, self.n, o, z, I6, np.empty(self.n), w)
        G = np.empty((self.n, self.n))
        chain_gravity_jacobian(self.chain, self.n, z, w, G)
        return G

    def aba(self, q, qd, tau) -> np.ndarray:
        """``M^{-1} (tau - C qd - g)`` (n,) rad/s^2 by the articulated-body algorithm."""
        n = self.n
        _, o, z, _, _, I6 = self._kin(q)
        out = np.empty(n)
        chain_aba(self.chain, n, o, z, I6, np.asarray(qd, dtype=np.float64),
                  np.asarray(tau, dtype=np.float64), out, np.empty((n, 21)),
                  np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 2)))
        return out

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """``M^{-1} (tau - C qd - g)`` (n,) rad/s^2 by CRBA and Cholesky."""
        out = np.empty(self.n)
        chain_forward_dynamics(self.chain, self.n, np.asarray(q, dtype=np.float64),
                               np.asarray(qd, dtype=np.float64),
                               np.asarray(tau, dtype=np.float64), out)
        return out
