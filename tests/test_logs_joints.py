"""sensor_msgs/JointState in: the pose from the arm's kinematics (issue 10).

A joint trajectory is recorded as a ``/joint_states`` topic (names in another
order than the arm's, an extra gripper joint) at 500 Hz with ROS-like jitter,
with the F/T wrench at 1 kHz in a rotated sensor frame that turns with the
arm's own end-effector.  Read back with ``--arm``, the positions and
orientations must be those of the arm's kinematics -- the thesis's laboratory
arm (C.1)-(C.3), and the Panda checked against Pinocchio on the full URDF,
fingers and all, independently of the reduced model the reader uses -- and
the force the one recorded.  The identification of the demo through a
JointState bag is checked in ``test_logs_sources.py`` (it reuses that file's
demo).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from impedance_pbd.cli import main
from impedance_pbd.errors import InputError
from impedance_pbd.logs import (
    DemonstrationLog,
    RecordingSpec,
    SourceOptions,
    read_log,
    read_source,
    write_recording,
)
from impedance_pbd.logs._frames import matrix_to_quat, quat_to_matrix

pytest.importorskip("rosbags")

T = np.arange(2500) * 1e-3
#: the contact force: zero in the free-motion window (0-0.5 s), smooth after it
_ENVELOPE = (T > 0.6) * (1 - np.exp(-((T - 0.6) / 0.1) ** 2))
F = np.column_stack([np.sin(T), np.cos(2 * T) - 1, -4 * (1 - np.cos(3 * T))]) * _ENVELOPE[:, None]


def _spec(arm, cols, **kw):
    return RecordingSpec(pose_type="JointState", pose_topic="/joint_states", arm=arm,
                         joint_columns=cols, **kw)


def _opts(spec, arm, **kw):
    return SourceOptions(joint_topic="/joint_states", arm=arm, wrench_topic=spec.wrench_topic,
                         force_sign=-1, sensor_rotation=spec.sensor_rotation,
                         tool_mass=spec.tool_mass, bias="auto", free_motion=(0.0, 0.5), **kw)


def _read(path, opts):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_source(path, opts)


def _at(t_new, t, a):
    return np.column_stack([np.interp(t_new, t, a[:, j]) for j in range(a.shape[1])])


@pytest.fixture(scope="module")
def lab_bag(tmp_path_factory):
    from impedance_pbd.robots import get_robot

    rb = get_robot("laboratory")
    q = np.column_stack([0.3 + 0.2 * np.sin(2 * np.pi * 0.5 * T),
                         0.8 + 0.3 * np.cos(2 * np.pi * 0.3 * T)])
    pos = np.array([rb.forward_kinematics(x) for x in q])
    log = DemonstrationLog(t=T, position=pos, force=F, extra={"th1": q[:, 0], "th2": q[:, 1]})
    spec = _spec("laboratory", ("th1", "th2"))
    path = write_recording(log, tmp_path_factory.mktemp("js") / "lab.bag", "ros1", spec)
    return path, spec, rb, q


def test_laboratory_joint_states_give_the_arms_pose(lab_bag):
    path, spec, rb, q = lab_bag
    back, rep = _read(path, _opts(spec, "laboratory"))
    tt = back.t + (rep["t_origin_ns"] - spec.epoch_ns) * 1e-9
    qq = _at(tt, T, q)
    pos = np.array([rb.forward_kinematics(x) for x in qq])
    R = np.array([rb.end_effector_rotation(x) for x in qq])
    # linear interpolation of 500 Hz samples of a smooth path: O(v' dt^2) ~ 1e-6 m
    assert np.max(np.abs(back.position - pos)) < 2e-6
    assert np.max(np.abs(np.abs(np.sum(back.orientation * matrix_to_quat(R), 1)) - 1)) < 1e-9
    assert np.max(np.abs(back.force - _at(tt, T, F))) < 2e-3  # bias fitted, weight removed
    assert np.allclose(rep["bias"]["force"], spec.bias, atol=1e-4)
    assert rep["joint_topic"] == "/joint_states" and rep["frames"]["base"] == "base"
    assert rep["frames"]["wrench"] == "sensor"
    assert [s["rate_hz"] for s in rep["streams"]] == pytest.approx([500, 1000], rel=1e-3)


def test_panda_joint_states_match_pinocchio_on_the_full_urdf(tmp_path):
    pin = pytest.importorskip("pinocchio")
    from impedance_pbd.robots import panda
    from impedance_pbd.robots._panda import example_robot_data_file

    arm = panda()
    q = arm.home + 0.15 * np.sin(2 * np.pi * np.outer(T, np.linspace(0.2, 0.5, 7)))
    log = DemonstrationLog(t=T, position=np.zeros((T.size, 3)), force=F,
                           extra={n: q[:, j] for j, n in enumerate(arm.joint_names)})
    spec = _spec("panda", ())
    path = write_recording(log, tmp_path / "panda", "mcap", spec)
    back, rep = _read(path, _opts(spec, "panda"))
    assert rep["frames"]["base"] == "panda_link0"
    # Pinocchio on the full model (fingers at the 0.01 m the bag gives them: they do not
    # move the TCP)
    full = pin.buildModelFromUrdf(example_robot_data_file("panda_description/urdf/panda.urdf"))
    data = full.createData()
    fid = full.getFrameId("panda_hand_tcp")
    tt = back.t + (rep["t_origin_ns"] - spec.epoch_ns) * 1e-9
    qq = _at(tt[::50], T, q)
    for k, x in enumerate(qq):
        pin.framesForwardKinematics(full, data, np.concatenate([x, [0.01, 0.01]]))
        M = data.oMf[fid]
        i = 50 * k
        assert np.allclose(back.position[i], M.translation, atol=5e-6)
        assert np.allclose(quat_to_matrix(back.orientation[i]), M.rotation, atol=5e-6)
    assert np.max(np.abs(back.force - _at(tt, T, F))) < 2e-3


@pytest.mark.parametrize("opts,match", [
    (dict(arm="panda"), r"no joint 'panda_joint1' of the arm \(its joints: gripper_finger"),
    (dict(joint_topic="/ft/wrench"), r"holds geometry_msgs/msg/WrenchStamped, which cannot "
                                     r"give joint positions"),
    (dict(joint_topic="/nope"), r"no topic '/nope' in the bag"),
    (dict(arm="simulation", ee_frame="tool0"), r"--ee-frame: the simulation arm has one"),
    (dict(arm="panda", ee_frame="flange"), r"--ee-frame: frame 'flange' does not exist in the "
                                           r"panda"),
    (dict(frames=("world", "tool")), r"gives the pose in its base frame 'base'; frame 'world' "
                                     r"does not exist"),
    (dict(arm="no_such.urdf"), r"--arm: expected laboratory, simulation, panda or a URDF file"),
])
def test_bad_joint_input_is_one_line(lab_bag, opts, match):
    path, spec, _rb, _q = lab_bag
    base = _opts(spec, "laboratory")
    with pytest.raises(InputError, match=match) as e:
        read_source(path, base.replace(**opts))
    assert "\n" not in str(e.value)


def test_joint_topic_options_checked():
    with pytest.raises(InputError, match="give --arm"):
        SourceOptions(joint_topic="/joint_states")
    with pytest.raises(InputError, match="not both"):
        SourceOptions(joint_topic="/joint_states", arm="panda", pose_topic="/p")


def test_cli_convert_joint_states(lab_bag, tmp_path, capsys):
    path, spec, _rb, _q = lab_bag
    common = ["--wrench-topic", spec.wrench_topic, "--force-is-reaction", "--sensor-rotation",
              ",".join(map(str, spec.sensor_rotation)), "--tool-mass", str(spec.tool_mass),
              "--bias", "auto", "--free-motion", "0:0.5"]
    out = tmp_path / "lab.csv"
    prof = tmp_path / "robot.toml"
    rc = main(["convert", str(path), "--out", str(out), "--joint-topic", "/joint_states",
               "--arm", "laboratory", *common, "--save-profile", str(prof)])
    assert rc == 0, capsys.readouterr().err
    assert main(["convert", str(path), "--out", str(tmp_path / "again.csv"), "--profile",
                 str(prof)]) == 0  # the joint options saved and reused
    assert (tmp_path / "again.csv").read_bytes() == out.read_bytes()
    assert main(["topics", str(path)]) == 0
    assert "joints: joint2, joint1, gripper_finger_joint" in capsys.readouterr().out
    direct, _ = _read(path, _opts(spec, "laboratory"))
    got = read_log(out)
    assert np.array_equal(got.position, direct.position)
    assert np.allclose(got.orientation, direct.orientation, rtol=0, atol=1e-15)  # renormalised
    capsys.readouterr()
    for extra, needle in ((["--arm", "panda"], "no joint 'panda_joint1'"),
                          ([], "joint positions need the arm's kinematics")):
        bad = tmp_path / "bad.csv"
        argv = ["convert", str(path), "--out", str(bad), "--joint-topic", "/joint_states",
                *extra, *common]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err
        assert not bad.exists()


PLANAR_URDF = """<robot name="planar2">
  <link name="base_link"/><link name="l1"/><link name="l2"/><link name="tip"/><link name="finger"/>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="elbow" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <joint name="tcp" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.3 0 0"/>
  </joint>
  <joint name="grip" type="prismatic"><parent link="l2"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="1"/></joint>
</robot>
"""


def test_urdf_arm_matches_the_closed_form(tmp_path):
    """A URDF file arm (with a gripper joint that does not move the TCP, locked): the pose is
    the planar two-link closed form x = l1 c1 + l2 c12, y = l1 s1 + l2 s12, yaw q1 + q2."""
    pytest.importorskip("pinocchio")
    urdf = tmp_path / "planar2.urdf"
    urdf.write_text(PLANAR_URDF)
    q = np.column_stack([0.3 + 0.4 * np.sin(T), -0.5 + 0.3 * np.cos(2 * T)])
    log = DemonstrationLog(t=T, position=np.zeros((T.size, 3)), force=F,
                           extra={"shoulder": q[:, 0], "elbow": q[:, 1]})
    spec = _spec(str(urdf), (), ee_frame="tip")
    path = write_recording(log, tmp_path / "planar.bag", "ros1", spec)
    with pytest.raises(InputError, match="name the end-effector frame with --ee-frame"):
        read_source(path, _opts(spec, str(urdf)))
    with pytest.raises(InputError, match="--ee-frame: frame 'hand' does not exist in"):
        read_source(path, _opts(spec, str(urdf), ee_frame="hand"))
    back, rep = _read(path, _opts(spec, str(urdf), ee_frame="tip"))
    assert rep["frames"]["base"] == "base_link"
    qq = _at(back.t + (rep["t_origin_ns"] - spec.epoch_ns) * 1e-9, T, q)
    a, b = qq[:, 0], qq[:, 0] + qq[:, 1]
    x = np.column_stack([0.4 * np.cos(a) + 0.3 * np.cos(b), 0.4 * np.sin(a) + 0.3 * np.sin(b),
                         np.zeros_like(a)])
    assert np.max(np.abs(back.position - x)) < 2e-6  # linear interpolation of 500 Hz samples
    yaw = np.column_stack([np.zeros_like(b), np.zeros_like(b), np.sin(b / 2), np.cos(b / 2)])
    assert np.max(np.abs(np.abs(np.sum(back.orientation * yaw, 1)) - 1)) < 1e-9


def _joint_bag(path, fmt, publishers, n=300):
    """A JointState topic from several publishers (names, frame_id, velocity/effort size),
    interleaved, with rosbags' own writer and serializer."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    Ty = ts.types
    typ = "sensor_msgs/msg/JointState"
    rng = np.random.default_rng(3)
    rows, truth = [], {}
    for k in range(n):
        names, frame, extra = publishers[k % len(publishers)]
        ns = 1_700_000_000_000_000_000 + k * 2_000_000 + int(rng.integers(0, 1000))
        pos = rng.normal(size=len(names))
        truth.setdefault(names, []).append((ns, pos))
        h = dict(stamp=Ty["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                 frame_id=frame)
        if fmt == "ros1":
            h["seq"] = k
        m = Ty[typ](header=Ty["std_msgs/msg/Header"](**h), name=list(names), position=pos,
                    velocity=rng.normal(size=extra), effort=rng.normal(size=extra))
        rows.append((ns, m))
    if fmt == "ros1":
        from rosbags.rosbag1 import Writer

        w, ser = Writer(path), ts.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        w, ser = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP), ts.serialize_cdr
    with w:
        c = w.add_connection("/joint_states", typ, typestore=ts)
        for ns, m in rows:
            w.write(c, ns, ser(m, typ))
    return path, truth


# odd name and frame lengths: every CDR padding case (names of length 1..4 mod 4)
ARM = ("a", "elbow_joint", "wr", "j_3")


@pytest.mark.parametrize("fmt", ["ros1", "mcap"])
@pytest.mark.parametrize("extra", [0, 4])
def test_bulk_joint_state_decoding_is_rosbags_deserializer(tmp_path, fmt, extra):
    """One publisher: decoded in bulk with numpy; the stamps and the arm's positions (picked
    by name from a message of other order and more joints) are those rosbags gives."""
    from impedance_pbd.logs._ros import _FixedJoints, open_bag, read_joint_stream

    names = ("wr", "gripper", "j_3", "a", "elbow_joint")
    path, truth = _joint_bag(tmp_path / ("j.bag" if fmt == "ros1" else "j"), fmt,
                             [(names, "base_x", extra)])
    with open_bag(path) as r:
        conns = [c for c in r.connections if c.topic == "/joint_states"]
        acc = _FixedJoints(r.is2, 7)  # capacity exceeded: grown
        assert all(acc.add(ts, raw) for _c, ts, raw in r.messages(connections=conns))
        assert acc.finish(r, "sensor_msgs/msg/JointState") is not None  # the bulk path
        st, q, frame = read_joint_stream(r, path, "/joint_states", ARM)
    ns = np.array([x[0] for x in truth[names]])
    ref = np.array([x[1] for x in truth[names]])[:, [names.index(j) for j in ARM]]
    assert np.array_equal(st, ns) and np.array_equal(q, ref) and frame == "base_x"


@pytest.mark.parametrize("fmt", ["ros1", "mcap"])
def test_two_publishers_on_one_joint_topic(tmp_path, fmt):
    """A gripper's JointState interleaved with the arm's: the layout changes, the message by
    message path skips the gripper's and gives the arm's exactly."""
    from impedance_pbd.logs._ros import open_bag, read_joint_stream

    pubs = [(tuple(reversed(ARM)), "", 0), (("finger_1", "finger_2"), "hand", 2)]
    path, truth = _joint_bag(tmp_path / ("j2.bag" if fmt == "ros1" else "j2"), fmt, pubs)
    with open_bag(path) as r:
        st, q, _frame = read_joint_stream(r, path, "/joint_states", ARM)
    names = pubs[0][0]
    ns = np.array([x[0] for x in truth[names]])
    ref = np.array([x[1] for x in truth[names]])[:, [names.index(j) for j in ARM]]
    assert np.array_equal(st, ns) and np.array_equal(q, ref)


def test_bulk_joint_state_errors_are_one_line(tmp_path):
    from impedance_pbd.logs._ros import open_bag, read_joint_stream

    path, _ = _joint_bag(tmp_path / "j.bag", "ros1", [(("a", "wr"), "", 0)], n=20)
    with open_bag(path) as r:
        with pytest.raises(InputError, match=r"message 0 has no joint 'elbow_joint' of the arm"
                                             r" \(it has a, wr\)"):
            read_joint_stream(r, path, "/joint_states", ARM)
        with pytest.raises(InputError, match=r"has no joint 'x' of the arm \(its joints: a, "
                                             r"wr\); expected x"):
            read_joint_stream(r, path, "/joint_states", ("x",))


@pytest.mark.parametrize("name", ["laboratory", "simulation"])
def test_vectorised_thesis_kinematics_is_the_arms_own(name):
    """All samples at once, the same numbers as the arm's per-sample (C.1)-(C.3) / (B.2)-(B.5)
    methods, and quaternions that are scipy's of those rotations (every Shepperd branch)."""
    from scipy.spatial.transform import Rotation

    from impedance_pbd.logs._joints import load_arm

    arm = load_arm(name)
    rb = arm.model
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, (3000, 2))
    pos, quat = arm.poses(q)
    assert np.max(np.abs(pos - np.array([rb.forward_kinematics(x) for x in q]))) <= 1e-15
    R = np.array([rb.end_effector_rotation(x) for x in q])
    ref = Rotation.from_matrix(R).as_quat()
    assert np.max(np.abs(np.abs(np.sum(quat * ref, 1)) - 1)) < 1e-14
    assert np.max(np.abs(quat_to_matrix(quat) - R)) < 1e-14
    assert np.all(quat[:, 3] >= 0)
    tr = np.trace(R, axis1=1, axis2=2)
    assert np.any(tr > 0) and np.any(tr <= 0)  # both branches exercised


CHAIN_URDF = """<robot name="chain">
  <link name="base_link"/><link name="a"/><link name="b"/><link name="c"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0.1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0" rpy="0 0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0 0.1 0.05" rpy="0 0 0.7"/><axis xyz="{axis}"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="tcp" type="fixed"><parent link="c"/><child link="tool"/>
    <origin xyz="0.05 0 0.02" rpy="0.2 -0.1 0.4"/></joint>
</robot>
"""


@pytest.mark.parametrize("which", ["panda", "aligned", "unaligned"])
def test_urdf_chain_poses_for_all_samples_are_pinocchios(tmp_path, which):
    """URDF arms' poses for every sample at once (joint placements and axes composed with
    numpy, a prismatic joint among them) agree with Pinocchio's forwardKinematics +
    updateFramePlacement per sample; a chain with a joint about an axis that is not a
    coordinate axis (Pinocchio's RevoluteUnaligned) goes through Pinocchio."""
    pytest.importorskip("pinocchio")
    from impedance_pbd.logs._joints import _chain, load_arm

    if which == "panda":
        arm = load_arm("panda")
    else:
        p = tmp_path / "chain.urdf"
        p.write_text(CHAIN_URDF.replace("{axis}", "0 0 1" if which == "aligned" else "0 0.6 0.8"))
        arm = load_arm(str(p), "tool")
    m = arm.model
    assert (_chain(m) is None) == (which == "unaligned")
    q = np.random.default_rng(5).uniform(-1.0, 1.0, (400, m.dof))
    if which == "panda":
        q = q + m.home
    pos, quat = arm.poses(q)
    for k in range(0, 400, 7):
        p_ref, R_ref = m.end_effector_pose(q[k])
        assert np.max(np.abs(pos[k] - p_ref)) < 1e-12
        assert np.max(np.abs(quat_to_matrix(quat[k]) - R_ref)) < 1e-12
