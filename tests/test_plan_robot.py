"""The arm ``plan.json`` names, and its inertia scaling, for each kind of source (issue 10).

A canonical log is planned for the scenario's arm (its ``B_theta`` per joint,
docs/theory.md (4.9)); a ``sensor_msgs/JointState`` recording for the arm
``--arm`` names (a thesis arm, ``panda``, or the URDF's ``<robot name>``);
any other recording for none; ``--robot`` overrides.  ``inertia_scaling`` is
kept, sized to the arm's joints, only where the arm is the scenario's, and
omitted (``null``) otherwise.

The data: a press-and-wipe made in joint space.  For the laboratory arm, a
joint path from the thesis's forward kinematics (C.1)-(C.3) against a plane
through a point of it; for a URDF arm, a planar two-link arm moving in the
x-z plane (joint axes along y), whose joint path comes from the closed-form
inverse kinematics of a tip that slides 3 mm into the plane ``z = -0.35``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from impedance_pbd.cli import main
from impedance_pbd.logs import DemonstrationLog, RecordingSpec, write_log, write_recording

pytest.importorskip("rosbags")

T = np.arange(4000) * 1e-3
K_E = 3000.0  # N/m, the plane's stiffness
#: a clean sensor: in the end-effector frame, no tool weight, no bias (it reports the
#: reaction on the robot, as the recordings write it: --force-is-reaction)
CLEAN = dict(sensor_rotation=(0.0, 0.0, 0.0, 1.0), tool_mass=0.0, bias=(0.0, 0.0, 0.0),
             torque_bias=(0.0, 0.0, 0.0))
WRENCH = RecordingSpec().wrench_topic


def _smooth(a, b):
    s = np.clip((T - a) / (b - a), 0, 1)
    return s * s * (3 - 2 * s)


def _lab_log():
    """Laboratory arm: a joint path against a plane tangent to the q2 direction at qc."""
    from impedance_pbd.robots import get_robot

    rb = get_robot("laboratory")
    qc = np.array([0.3, 0.8])
    J = rb.jacobian(qc)
    j2 = J[:, 1] / np.linalg.norm(J[:, 1])
    n = -(J[:, 0] - (J[:, 0] @ j2) * j2)
    n /= np.linalg.norm(n)  # outward normal: q1 up drives the tip into the plane
    q = np.column_stack([qc[0] - 0.05 + 0.06 * (_smooth(0.5, 1.5) - _smooth(3.0, 3.8)),
                         qc[1] + 0.15 * np.sin(2 * np.pi * 0.4 * np.maximum(T - 1.5, 0))])
    pos = np.array([rb.forward_kinematics(x) for x in q])
    d = np.maximum(0.0, -(pos - rb.forward_kinematics(qc)) @ n)
    return DemonstrationLog(t=T, position=pos, force=-K_E * d[:, None] * n,
                            extra={"theta1": q[:, 0], "theta2": q[:, 1]})


L1, L2 = 0.4, 0.3
URDF = f"""<robot name="planar_xz">
  <link name="base_link"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="l1"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="elbow" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="{L1} 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10"
    velocity="5"/></joint>
  <joint name="tcp" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="{L2} 0 0"/></joint>
</robot>
"""


def _urdf_log():
    """Planar x-z arm: tip (L1 c1 + L2 c12, 0, -(L1 s1 + L2 s12)); the joints from the
    closed-form inverse kinematics of a tip sliding along x 3 mm into z = -0.35."""
    z0 = -0.35
    x = 0.45 + 0.05 * np.sin(2 * np.pi * 0.4 * np.maximum(T - 1.5, 0))
    z = z0 + 0.005 - 0.008 * (_smooth(0.5, 1.5) - _smooth(3.0, 3.8))
    # rotation about +y by q takes x to (cos q, 0, -sin q): the tip is at angle -z, x
    c2 = (x**2 + z**2 - L1**2 - L2**2) / (2 * L1 * L2)
    q2 = -np.arccos(c2)
    q1 = np.arctan2(-z, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    d = np.maximum(0.0, z0 - z)
    f = np.zeros((T.size, 3))
    f[:, 2] = -K_E * d
    return DemonstrationLog(t=T, position=np.column_stack([x, 0 * x, z]), force=f,
                            extra={"shoulder": q1, "elbow": q2})


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    d = tmp_path_factory.mktemp("robot")
    lab = _lab_log()
    write_log(lab, d / "lab.csv")
    js = RecordingSpec(pose_type="JointState", pose_topic="/joint_states", arm="laboratory",
                       joint_columns=("theta1", "theta2"), **CLEAN)
    urdf = d / "planar_xz.urdf"
    urdf.write_text(URDF)
    ujs = RecordingSpec(pose_type="JointState", pose_topic="/joint_states", arm=str(urdf),
                        ee_frame="tip", joint_columns=("shoulder", "elbow"), **CLEAN)
    return {"csv": d / "lab.csv", "urdf": urdf,
            "lab_js": write_recording(lab, d / "lab_js.bag", "ros1", js),
            "pose": write_recording(lab, d / "pose.bag", "ros1",
                                    RecordingSpec(**CLEAN)),
            "urdf_js": write_recording(_urdf_log(), d / "urdf_js.bag", "ros1", ujs)}


def _plan(tmp_path, capsys, src, *argv):
    out = tmp_path / "plan"
    rc = main(["plan", str(src), "--out", str(out), *map(str, argv)])
    err = capsys.readouterr().err
    assert rc == 0, err
    return json.loads((out / "plan.json").read_text()), err, out


JS = ("--joint-topic", "/joint_states", "--wrench-topic", WRENCH, "--force-is-reaction")


def test_joint_state_plan_names_its_thesis_arm_with_its_inertia_scaling(tmp_path, capsys,
                                                                         sources):
    """--arm laboratory, the scenario's arm: named, B_theta kept, one per joint (2)."""
    meta, _err, out = _plan(tmp_path, capsys, sources["lab_js"], *JS, "--arm", "laboratory")
    assert meta["robot"] == "laboratory"
    # the wipe-laboratory scenario's [replay] B_theta (docs/theory.md §9: 0.1274 free,
    # 0.091 constrained), one per joint of the two-joint arm
    assert meta["free_gains"]["inertia_scaling"] == [0.1274, 0.1274]
    assert meta["constrained_gains"]["inertia_scaling"] == [0.091, 0.091]
    assert "robot: \"laboratory\"" in (out / "plan_gains.yaml").read_text()
    ref, _e, _o = _plan(tmp_path / "csv", capsys, sources["csv"])  # the same arm's table log
    assert ref["robot"] == "laboratory"
    assert ref["free_gains"]["inertia_scaling"] == meta["free_gains"]["inertia_scaling"]


def test_urdf_arm_plan_names_the_urdf_robot_and_omits_inertia_scaling(tmp_path, capsys,
                                                                      sources):
    meta, err, out = _plan(tmp_path, capsys, sources["urdf_js"], *JS, "--arm",
                           sources["urdf"], "--ee-frame", "tip")
    assert meta["robot"] == "planar_xz"  # the URDF's <robot name>
    assert meta["free_gains"]["inertia_scaling"] is None
    assert meta["constrained_gains"]["inertia_scaling"] is None
    assert meta["frame_id"] == "base_link"
    assert "inertia_scaling omitted" in err and "planar_xz" in err
    # the plane z = -0.35 with outward normal +z, found from the URDF arm's poses
    assert np.allclose(meta["contacts"][0]["normal"], [0, 0, 1], atol=2e-3)
    assert 'robot: "planar_xz"' in (out / "plan_gains.yaml").read_text()


@pytest.mark.parametrize("src,argv,robot,kept", [
    ("pose", (), None, False),  # a pose bag: the arm is unknown
    ("pose", ("--robot", "laboratory"), "laboratory", True),
    ("lab_js", ("--arm", "laboratory", "--robot", "panda"), "panda", False),
    ("csv", ("--robot", "none"), None, False),
], ids=["pose-bag", "pose-bag-robot", "joint-bag-robot-override", "csv-robot-none"])
def test_robot_option_and_unknown_arms(tmp_path, capsys, sources, src, argv, robot, kept):
    extra = JS if src == "lab_js" else (
        ("--pose-topic", RecordingSpec().pose_topic, "--wrench-topic", WRENCH,
         "--force-is-reaction")
        if src == "pose" else ())
    meta, _err, _out = _plan(tmp_path, capsys, sources[src], *extra, *argv)
    assert meta["robot"] == robot
    b = meta["constrained_gains"]["inertia_scaling"]
    assert (b == [0.091, 0.091]) if kept else b is None


def test_arm_name_of_a_urdf_without_a_name(tmp_path):
    from impedance_pbd.logs._joints import arm_name

    p = tmp_path / "my_arm.urdf"
    p.write_text("<robot><link name='a'/></robot>")
    assert arm_name(str(p)) == "my_arm"
    assert arm_name("panda") == "panda"
