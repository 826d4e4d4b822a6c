"""Bad source input through every command that reads a SOURCE: one line naming it, exit 2.

The issue's cases -- a missing topic, a message type that cannot give a pose,
streams that do not overlap, a frame that does not exist, a joint the arm has
but the JointState lacks -- through ``convert``, ``identify``, ``plan`` and
``replay`` (the shared source options), and the output directory checked
against every input the source options read (SOURCE, ``--profile``, a URDF
``--arm``), before any work, leaving every file as it was (issue 10).
"""

from __future__ import annotations

import numpy as np
import pytest

from impedance_pbd.cli import main

pytest.importorskip("rosbags")

POSE, WRENCH = "/robot/ee_pose", "/ft/wrench"


def _bag(path, pose_t, wrench_t, joint_t=()):
    """A ROS 1 bag: PoseStamped, WrenchStamped and JointState (joint1 only) at these times."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    V, P, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Point"], T[
        "geometry_msgs/msg/Quaternion"]

    def hdr(t, frame):
        ns = 1_000_000_000 + int(round(t * 1e9))
        return Header(seq=0, stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame), ns

    rows = []
    for t in pose_t:
        h, ns = hdr(t, "base")
        rows.append((ns, POSE, "geometry_msgs/msg/PoseStamped", T["geometry_msgs/msg/PoseStamped"](
            header=h, pose=T["geometry_msgs/msg/Pose"](position=P(x=0.4, y=0.1, z=-0.4 + t * 1e-3),
                                                       orientation=Q(x=0, y=0, z=0, w=1)))))
    for t in wrench_t:
        h, ns = hdr(t, "base")
        rows.append((ns, WRENCH, "geometry_msgs/msg/WrenchStamped",
                     T["geometry_msgs/msg/WrenchStamped"](header=h, wrench=T[
                         "geometry_msgs/msg/Wrench"](force=V(x=0, y=0, z=-1.0),
                                                     torque=V(x=0, y=0, z=0)))))
    for t in joint_t:
        h, ns = hdr(t, "")
        rows.append((ns, "/joint_states", "sensor_msgs/msg/JointState", T[
            "sensor_msgs/msg/JointState"](header=h, name=["joint1"], position=np.array([0.1]),
                                          velocity=np.zeros(0), effort=np.zeros(0))))
    rows.sort(key=lambda r: r[0])
    with Writer(path) as w:
        conns = {}
        for ns, topic, typ, m in rows:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=ts)
            w.write(conns[topic], ns, ts.serialize_ros1(m, typ))
    return path


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("bags")
    t = np.arange(200) * 2e-3
    return {"good": _bag(d / "good.bag", t, t, joint_t=t),
            "apart": _bag(d / "apart.bag", t, 5.0 + t)}


COMMANDS = {"convert": lambda out: ["--out", str(out / "log.csv")],
            "identify": lambda out: ["--out", str(out)],
            "plan": lambda out: ["--out", str(out)],
            "replay": lambda out: ["--out", str(out), "--scenario", "wipe-laboratory"]}

CASES = [
    ("good", ["--pose-topic", "/nope", "--wrench-topic", WRENCH], "no topic '/nope' in the bag"),
    ("good", ["--pose-topic", WRENCH, "--wrench-topic", WRENCH],
     "holds geometry_msgs/msg/WrenchStamped, which cannot give a pose"),
    ("apart", ["--pose-topic", POSE, "--wrench-topic", WRENCH], "do not overlap"),
    ("good", ["--pose-topic", POSE, "--wrench-topic", WRENCH, "--frames", "map:tool"],
     "frame 'map' does not exist on that topic"),
    ("good", ["--joint-topic", "/joint_states", "--arm", "laboratory", "--wrench-topic", WRENCH],
     "message 0 has no joint 'joint2' of the arm"),
]


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("bag,argv,needle", CASES, ids=[c[2].split()[-1] for c in CASES])
def test_bad_source_is_one_line_exit_2(bags, tmp_path, capsys, command, bag, argv, needle):
    out = tmp_path / "out"
    rc = main([command, str(bags[bag]), *COMMANDS[command](out), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0], err
    assert str(bags[bag]) in err[0] and "Traceback" not in err[0]
    assert not out.exists()


@pytest.mark.parametrize("command", ["plan", "replay", "identify"])
def test_out_may_not_be_the_profile_or_a_urdf(bags, tmp_path, capsys, command):
    prof = tmp_path / "p.toml"
    prof.write_text('[log]\npose_topic = "/robot/ee_pose"\n')
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("<robot name='a'/>")
    # a URDF arm named only in a profile is an input too
    arm_prof = tmp_path / "arm.toml"
    arm_prof.write_text(f'[log]\narm = "{urdf}"\n')
    extra = ["--scenario", "wipe-laboratory"] if command == "replay" else []
    for argv, target in ((["--profile", str(prof), "--out", str(prof)], prof),
                         (["--profile", str(prof), "--out", str(prof / "sub")], prof),
                         (["--arm", str(urdf), "--out", str(urdf)], urdf),
                         (["--arm", str(urdf), "--out", str(urdf / "sub")], urdf),
                         (["--profile", str(arm_prof), "--out", str(urdf)], urdf),
                         (["--profile", str(arm_prof), "--out", str(urdf / "x" / "y")], urdf)):
        rc = main([command, str(bags["good"]), *extra, *argv])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1, err
        assert f"lies inside the input {target}" in err[0], err
        assert "Traceback" not in err[0]
    assert prof.read_text() == '[log]\npose_topic = "/robot/ee_pose"\n'
    assert urdf.read_text() == "<robot name='a'/>"
    assert arm_prof.read_text() == f'[log]\narm = "{urdf}"\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.toml", "arm.urdf", "p.toml"]
