"""Joint positions to the end-effector pose, for the arms whose kinematics the project knows.

A ``sensor_msgs/JointState`` topic gives joint positions, not a pose; with an
arm model the pose follows from the forward kinematics ``x = Lambda(q)`` and
the end-effector rotation (thesis (B.3)-(B.5) for the simulation arm,
(C.1)-(C.3) for the laboratory arm; Pinocchio's frame placement for a URDF
arm; docs/theory.md §3.2, §3.3 and §5.6, "Recorded joint positions").  :func:`load_arm` resolves the
``--arm`` option: ``laboratory`` or ``simulation`` (the thesis's two planar
arms, joints named ``joint1``, ``joint2``, base frame ``base``), ``panda``
(the shipped Franka Emika Panda, end-effector frame ``panda_hand_tcp``) or a
URDF file (``--ee-frame`` names the end-effector frame; joints that do not
move it, e.g. a gripper's fingers, are locked, which leaves its pose exact).
The JointState's joints are matched to the arm's by name.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from impedance_pbd.errors import InputError

__all__ = ["ArmKinematics", "load_arm", "arm_name", "THESIS_JOINT_NAMES", "ARM_CHOICES"]

#: Joint names the thesis's planar arms answer to in a JointState message.
THESIS_JOINT_NAMES = ("joint1", "joint2")

#: Named arms of ``--arm`` (anything else is a URDF file).
ARM_CHOICES = ("laboratory", "simulation", "panda")


@dataclass(frozen=True)
class ArmKinematics:
    """The forward kinematics of one arm, over a series of joint positions.

    Attributes
    ----------
    name : str
        The arm (``laboratory``, ``simulation``, ``panda`` or the URDF's robot name).
    joint_names : tuple of str
        The arm's joints, in the order of ``q``.
    base_frame : str
        The frame the poses are in (the URDF's root link; ``base`` for the thesis arms).
    ee_frame : str
        The end-effector frame whose pose is given.
    model : object
        The :class:`impedance_pbd.robots.Robot` or :class:`impedance_pbd.robots.UrdfArm`.
    """

    name: str
    joint_names: tuple[str, ...]
    base_frame: str
    ee_frame: str
    model: Any

    def poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector positions and orientations of a joint trajectory.

        Parameters
        ----------
        q : array, shape (n, dof)
            Joint positions, rad (m for a prismatic joint).

        Returns
        -------
        position : array, shape (n, 3)
            m, base frame.
        quaternion : array, shape (n, 4)
            ``qx, qy, qz, qw`` of the end-effector frame in the base frame, ``qw >= 0``.
        """
        from impedance_pbd.logs._frames import matrix_to_quat

        q = np.asarray(q, dtype=float)
        thesis = self.name in ("laboratory", "simulation") and q.ndim == 2 and q.shape[1] == 2
        n = q.shape[0]
        pos, quat = np.empty((n, 3)), np.empty((n, 4))
        # in blocks: the rotation matrices (72 bytes a sample) are held one block at a time
        for i in range(0, max(n, 1), _BLOCK):
            qb = q[i:i + _BLOCK]
            p, rot = (self.model.tip_poses(qb) if thesis
                      else _pinocchio_poses(self.model, qb))
            pos[i:i + _BLOCK] = p
            quat[i:i + _BLOCK] = matrix_to_quat(rot)
        return pos, quat


#: samples of a joint trajectory evaluated at a time by :meth:`ArmKinematics.poses`
_BLOCK = 65536

#: Pinocchio joint models the vectorised chain evaluates: axis and kind (R revolute,
#: P prismatic)
_AXES = {"JointModelRX": ((1.0, 0.0, 0.0), "R"), "JointModelRY": ((0.0, 1.0, 0.0), "R"),
         "JointModelRZ": ((0.0, 0.0, 1.0), "R"), "JointModelPX": ((1.0, 0.0, 0.0), "P"),
         "JointModelPY": ((0.0, 1.0, 0.0), "P"), "JointModelPZ": ((0.0, 0.0, 1.0), "P")}


def _chain(m):
    """A UrdfArm's end-effector chain as fixed placements and joint axes, or ``None``.

    From the root to the end-effector frame: per joint its placement in its
    parent ``(R, p)``, its axis, its kind and its index in ``q``, then the
    frame's placement in its joint.  ``None`` when a joint on the chain is
    of another kind (a continuous joint's two-number ``q``, a free-flyer);
    those arms go through Pinocchio sample by sample.
    """
    model = m.model
    frame = model.frames[m.frame_id]
    joints = []
    for j in list(model.supports[frame.parentJoint])[1:]:
        jm = model.joints[j]
        ax = _AXES.get(jm.shortname())
        if ax is None or jm.nq != 1:
            return None
        M = model.jointPlacements[j]
        joints.append((np.array(M.rotation), np.array(M.translation), np.array(ax[0]), ax[1],
                       int(jm.idx_q)))
    F = frame.placement
    return joints, (np.array(F.rotation), np.array(F.translation))


def _axis_rotation(axis: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Rotations by angles ``a`` (n,) about a coordinate axis, shape (n, 3, 3)."""
    i = int(np.argmax(axis))
    j, k = (i + 1) % 3, (i + 2) % 3
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((a.size, 3, 3))
    R[:, i, i] = 1.0
    R[:, j, j], R[:, j, k], R[:, k, j], R[:, k, k] = c, -s, s, c
    return R


def _chain_poses(chain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics of a serial chain for every sample at once.

    ``T = prod_j (M_j Rot(axis_j, q_j))`` (or ``M_j Trans(axis_j q_j)`` for a
    prismatic joint) times the frame's placement, the product Pinocchio's
    ``forwardKinematics`` and ``updateFramePlacement`` form joint by joint
    (``tests/test_logs_joints.py`` checks the two agree to 1e-12).
    """
    joints, (RF, pF) = chain
    n = q.shape[0]
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    p = np.zeros((n, 3))
    for RM, pM, axis, kind, iq in joints:
        p = p + R @ pM
        R = R @ RM
        if kind == "R":
            R = R @ _axis_rotation(axis, q[:, iq])
        else:
            p = p + (R @ axis) * q[:, iq, None]
    return p + R @ pF, R @ RF


def _pinocchio_poses(m, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample by sample: Pinocchio's forward kinematics and frame placement (a UrdfArm),
    or the model's own methods (any other arm)."""
    n = q.shape[0]
    pos = np.empty((n, 3))
    rot = np.empty((n, 3, 3))
    if hasattr(m, "end_effector_pose"):  # UrdfArm: one Pinocchio pass gives both
        if q.shape[1:] != (m.dof,):
            raise InputError(f"joint positions: expected shape (n, {m.dof}), got {q.shape}")
        chain = _chain(m)
        if chain is not None:
            return _chain_poses(chain, q)
        pin, model, data, fid = m._pin, m.model, m.data, m.frame_id
        fk, place = pin.forwardKinematics, pin.updateFramePlacement
        qc = np.ascontiguousarray(q)
        for k in range(n):
            fk(model, data, qc[k])
            oMf = place(model, data, fid)
            pos[k] = oMf.translation
            rot[k] = oMf.rotation
    else:
        for k in range(n):
            pos[k] = m.forward_kinematics(q[k])
            rot[k] = m.end_effector_rotation(q[k])
    return pos, rot


def _urdf_arm(path: str, ee_frame: str | None, option: str) -> ArmKinematics:
    from impedance_pbd.robots._urdf import UrdfArm, import_pinocchio

    if not os.path.isfile(path):
        raise InputError(f"{option}: expected {', '.join(ARM_CHOICES)} or a URDF file, got "
                         f"{path!r} (no such file)")
    pin = import_pinocchio()
    try:
        full = pin.buildModelFromUrdf(path)
    except (RuntimeError, ValueError) as exc:
        raise InputError(f"{option} {path}: cannot parse the URDF "
                         f"({' '.join(str(exc).split())[:120]})") from None
    frames = sorted({f.name for f in full.frames} - {"universe"})
    if not ee_frame:
        raise InputError(f"{option} {path}: name the end-effector frame with --ee-frame "
                         f"(frames: {', '.join(frames)})")
    if not full.existFrame(ee_frame):
        raise InputError(f"--ee-frame: frame {ee_frame!r} does not exist in {path} (frames: "
                         f"{', '.join(frames)})")
    parent = full.frames[full.getFrameId(ee_frame)].parentJoint
    chain = {int(j) for j in full.supports[parent]} - {0}
    locked = [full.names[j] for j in range(1, full.njoints) if j not in chain]
    arm = UrdfArm(path, ee_frame, locked_joints=locked)
    return ArmKinematics(arm.name, arm.joint_names, _root_link(arm), ee_frame, arm)


def _root_link(arm) -> str:
    """The URDF's root link: the first body frame attached to the universe."""
    body = arm._pin.FrameType.BODY
    return next((f.name for f in arm.model.frames if f.parentJoint == 0 and f.type == body),
                "base")


def load_arm(spec: str, ee_frame: str | None = None, option: str = "--arm") -> ArmKinematics:
    """The arm named by ``--arm``: ``laboratory``, ``simulation``, ``panda`` or a URDF file.

    Parameters
    ----------
    spec : str
        Arm name or URDF path.
    ee_frame : str, optional
        End-effector frame (URDF arms; for ``panda`` it replaces
        ``panda_hand_tcp``; the thesis arms have only their tip).
    option : str
        Names the option in messages.

    Returns
    -------
    ArmKinematics

    Raises
    ------
    InputError
        An unknown arm, an unreadable URDF, a missing or unknown ``ee_frame``
        (one line naming it and the frames there are).
    """
    if spec in ("laboratory", "simulation"):
        from impedance_pbd.robots import get_robot

        if ee_frame:
            raise InputError(f"--ee-frame: the {spec} arm has one end-effector frame (its tip, "
                             f"the last DH frame); --ee-frame is for URDF arms")
        return ArmKinematics(spec, THESIS_JOINT_NAMES, "base", "tip", get_robot(spec))
    if spec == "panda":
        import dataclasses
        from importlib import resources

        from impedance_pbd.robots._flexible import load_arm_config
        from impedance_pbd.robots._panda import PANDA_CONFIG

        with resources.as_file(resources.files("impedance_pbd.robots") / PANDA_CONFIG) as p:
            cfg = load_arm_config(p)
        if ee_frame and ee_frame != cfg.ee_frame:
            from impedance_pbd.robots._urdf import import_pinocchio

            full = import_pinocchio().buildModelFromUrdf(cfg.urdf)
            if not full.existFrame(ee_frame):
                frames = sorted({f.name for f in full.frames} - {"universe"})
                raise InputError(f"--ee-frame: frame {ee_frame!r} does not exist in the panda "
                                 f"(frames: {', '.join(frames)})")
            cfg = dataclasses.replace(cfg, ee_frame=ee_frame)
        arm = cfg.build()
        return ArmKinematics("panda", arm.joint_names, _root_link(arm), arm.ee_frame, arm)
    return _urdf_arm(str(spec), ee_frame, option)


def arm_name(spec: str) -> str:
    """The name of the arm ``--arm`` gives, without building its model.

    Parameters
    ----------
    spec : str
        ``laboratory``, ``simulation``, ``panda`` or a URDF file.

    Returns
    -------
    str
        The named arm, or the URDF's ``<robot name="...">`` (the name
        :class:`ArmKinematics` and Pinocchio give it), or the file's stem
        when the URDF names none (Pinocchio would then call it
        ``urdf-arm``; the stem says more).
    """
    if spec in ARM_CHOICES:
        return spec
    import xml.etree.ElementTree as ET

    try:
        name = ET.parse(spec).getroot().get("name")
    except (OSError, ET.ParseError):
        name = None  # (read_source has reported an unreadable URDF before this is asked)
    return name.strip() if name and name.strip() else os.path.splitext(os.path.basename(spec))[0]
