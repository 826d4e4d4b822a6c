"""Robots' recordings in: ROS 1 / ROS 2 (sqlite3, MCAP) bags, HDF5, mm/ms CSV (issue 10).

The recordings are made from the demo's own log (and a MuJoCo log) by
:func:`impedance_pbd.logs.write_recording`: pose at 500 Hz with ROS-like stamp
jitter, wrench at 1 kHz in a rotated sensor frame with a tool weight and a
bias, the sign of an F/T sensor, on separate topics.  Read back, they must give
the identification of the original log: segment boundaries within one sample,
normal within 0.1 degree, stiffness within 0.5 % (contacts of at least 0.2 s;
shorter touches are flagged unreliable by the identification itself).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from impedance_pbd.errors import InputError, InputWarning
from impedance_pbd.logs import (
    RecordingSpec,
    SourceOptions,
    list_topics,
    load_profile,
    profile_text,
    read_log,
    read_source,
    write_log,
    write_recording,
    write_table,
)
from impedance_pbd.logs._frames import (
    matrix_to_quat,
    quat_multiply,
    quat_to_matrix,
    slerp,
)
from impedance_pbd.pipeline import identify_log, load_task

pytest.importorskip("rosbags")
pytest.importorskip("h5py")

SPEC = RecordingSpec()
OPTS = SourceOptions(pose_topic=SPEC.pose_topic, wrench_topic=SPEC.wrench_topic, force_sign=-1,
                     sensor_rotation=SPEC.sensor_rotation, tool_mass=SPEC.tool_mass,
                     bias="auto", free_motion=(0.0, 1.5))


@pytest.fixture(scope="module")
def task():
    return load_task("wipe-laboratory")


@pytest.fixture(scope="module")
def demo(task):
    from impedance_pbd.pipeline._demonstrate import demonstrate

    log = demonstrate(task).log
    return log, identify_log(task, log)


def _quiet_read(path, opts):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        return read_source(path, opts)


def _same_identification(ref, got, offset, T):
    """Segments within one sample, normal 0.1 deg, stiffness 0.5 % (contacts >= 0.2 s)."""
    assert len(got.segments) == len(ref.segments)
    last = len(ref.segments) - 1
    for k, (a, b) in enumerate(zip(ref.segments, got.segments, strict=True)):
        assert a.in_contact == b.in_contact
        # boundaries, not the recording's own ends (the aligned span is the streams' overlap)
        if k > 0:
            assert abs(b.start_time + offset - a.start_time) <= 1.01 * T
        if k < last:
            assert abs(b.end_time + offset - a.end_time) <= 1.01 * T
        if a.in_contact and a.end_time - a.start_time >= 0.2:
            ang = np.degrees(np.arccos(min(1.0, abs(float(a.normal @ b.normal)))))
            assert ang < 0.1
            assert abs(b.apparent_stiffness / a.apparent_stiffness - 1) < 0.005


@pytest.mark.parametrize("fmt,name", [("ros1", "demo.bag"), ("sqlite3", "demo_sqlite"),
                                      ("mcap", "demo_mcap")])
def test_bag_gives_the_same_identification(tmp_path, task, demo, fmt, name):
    log, ref = demo
    path = write_recording(log, tmp_path / name, fmt, SPEC)
    back, rep = _quiet_read(path, OPTS)
    offset = (rep["t_origin_ns"] - SPEC.epoch_ns) * 1e-9
    assert rep["frames"]["wrench"] == "sensor"  # frame_id ft_sensor is not the base frame
    assert np.allclose(rep["bias"]["force"], SPEC.bias, atol=0.02)
    assert [s["rate_hz"] for s in rep["streams"]] == pytest.approx([500, 1000], rel=1e-3)
    assert back.sample_time == pytest.approx(1e-3, rel=1e-3)
    assert back.orientation is not None and {"tx", "ty", "tz"} <= set(back.extra)
    _same_identification(ref, identify_log(task, back), offset, log.sample_time)


def test_joint_states_give_the_same_identification(tmp_path, task, demo):
    """sensor_msgs/JointState (the demo's encoder positions, named joint1/joint2, in another
    order and with a gripper joint) through the laboratory arm's kinematics (C.1)-(C.3)."""
    log, ref = demo
    spec = RecordingSpec(pose_type="JointState", pose_topic="/joint_states", arm="laboratory",
                         joint_columns=("theta1", "theta2"))
    path = write_recording(log, tmp_path / "js.mcap.d", "mcap", spec)
    opts = dataclasses.replace(OPTS, pose_topic=None, joint_topic="/joint_states",
                               arm="laboratory")
    back, rep = _quiet_read(path, opts)
    offset = (rep["t_origin_ns"] - spec.epoch_ns) * 1e-9
    assert rep["frames"]["wrench"] == "sensor" and rep["arm"] == "laboratory"
    _same_identification(ref, identify_log(task, back), offset, log.sample_time)


def test_tf_pose_and_estimated_tool_mass(tmp_path, task, demo):
    """A TFMessage pose (frame pair) and the tool mass estimated from free-motion samples."""
    log, ref = demo
    spec = RecordingSpec(pose_type="TFMessage", pose_topic="/tf")
    path = write_recording(log, tmp_path / "tf.mcap.d", "mcap", spec)
    opts = OPTS.replace(pose_topic="/tf", frames=("base", "tool"), tool_mass="estimate")
    back, rep = _quiet_read(path, opts)
    assert rep["tool_mass"]["kg"] == pytest.approx(spec.tool_mass, rel=0.02)
    assert rep["tool_mass"]["orientation_spread_deg"] > 5
    offset = (rep["t_origin_ns"] - spec.epoch_ns) * 1e-9
    _same_identification(ref, identify_log(task, back), offset, log.sample_time)
    with pytest.raises(InputError, match="frame 'flange' does not exist"):
        read_source(path, opts.replace(frames=("base", "flange")))


def test_mujoco_log_through_a_bag(tmp_path):
    """An independent engine's log (MuJoCo, 3-D press) survives the bag round trip too."""
    pytest.importorskip("mujoco")
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from mujoco_probe import case

    from impedance_pbd.perception import EstimatorParams, data_axes, identify
    from impedance_pbd.pipeline._run import prefilter

    log, _truth = case("press_flat")
    path = write_recording(log, tmp_path / "mj.bag", "ros1", SPEC)
    back, rep = _quiet_read(path, OPTS.replace(free_motion=(0.0, 0.3)))
    offset = (rep["t_origin_ns"] - SPEC.epoch_ns) * 1e-9

    def ident(lg):
        axes = data_axes(lg.position, lg.force, 0.5)
        return identify(prefilter(lg, 50.0), EstimatorParams(axes=axes,
                                                             sample_time=lg.sample_time))

    _same_identification(ident(log), ident(back), offset, log.sample_time)


def test_hdf5_and_renamed_mm_ms_csv(tmp_path, task, demo):
    log, ref = demo
    h5 = write_recording(log, tmp_path / "demo.h5", "hdf5", SPEC)
    cols = {"t": "t", "position": "ee_pos", "force": "ft_force", "orientation": "ee_quat",
            "torque": "ft_torque"}
    with pytest.raises(InputError, match="holds 2 demonstrations.*--demo"):
        read_source(h5, OPTS.replace(columns=cols))
    back, rep = _quiet_read(h5, OPTS.replace(columns=cols, demo="demos/demo_0"))
    assert rep["kind"] == "hdf5" and rep["frames"]["wrench"] == "base"  # default for HDF5
    # the HDF5 wrench is in the sensor frame: say so
    back, rep = _quiet_read(h5, OPTS.replace(columns=cols, demo="demos/demo_0",
                                             wrench_frame="sensor"))
    _same_identification(ref, identify_log(task, back), 0.0, log.sample_time)
    # the original log in mm and ms with other column names
    c = log.columns()
    csv = tmp_path / "mm.csv"
    write_table({"time_ms": c["t"] * 1e3, "X": c["x"] * 1e3, "Y": c["y"] * 1e3,
                 "Z": c["z"] * 1e3, "Fx": c["fx"], "Fy": c["fy"], "Fz": c["fz"]}, csv)
    m = {"t": "time_ms", "x": "X", "y": "Y", "z": "Z", "fx": "Fx", "fy": "Fy", "fz": "Fz"}
    back, rep = _quiet_read(csv, SourceOptions(columns=m, position_unit="mm", time_unit="ms"))
    assert np.allclose(back.position, log.position, rtol=0, atol=1e-15)
    assert np.allclose(back.t, log.t, rtol=0, atol=1e-12)
    _same_identification(ref, identify_log(task, back), 0.0, log.sample_time)
    # the same through a saved profile
    prof = tmp_path / "profile.toml"
    prof.write_text(profile_text(SourceOptions(columns=m, position_unit="mm", time_unit="ms")))
    assert load_profile(prof).columns == m
    again, _ = _quiet_read(csv, load_profile(prof))
    assert np.array_equal(again.position, back.position)


def test_canonical_log_unchanged_by_read_source(tmp_path, demo):
    """A canonical log reads the same through read_source as through read_log, bit for bit."""
    log, _ = demo
    p = tmp_path / "d.csv"
    write_log(log, p)
    a = read_log(p)
    b, rep = read_source(p)
    assert rep["kind"] == "table"
    assert np.array_equal(a.t, b.t) and np.array_equal(a.position, b.position)
    assert np.array_equal(a.force, b.force) and a.extra.keys() == b.extra.keys()
    c, _ = read_source(p, SourceOptions(force_sign=-1))
    assert np.array_equal(c.force, -a.force)


def test_orientation_columns_carried(tmp_path, demo):
    log, _ = demo
    p = tmp_path / "q.csv"
    q = slerp(log.t, log.t[[0, -1]], np.array([[0, 0, 0, 1.0], [0, 0.3826834, 0, 0.9238795]]))
    cols = dict(log.columns())
    cols.update({"qx": q[:, 0] * 2, "qy": q[:, 1] * 2, "qz": q[:, 2] * 2, "qw": q[:, 3] * 2})
    write_table(cols, p)
    back = read_log(p)  # normalised on reading
    assert np.allclose(back.orientation, q, atol=1e-12)
    out = tmp_path / "q2.csv"
    write_log(back, out)
    assert np.array_equal(read_log(out).orientation, back.orientation)


def test_quaternion_helpers():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1
    R = quat_to_matrix(q)
    assert np.allclose(np.einsum("nij,nkj->nik", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(matrix_to_quat(R), q, atol=1e-12)
    prod = quat_to_matrix(quat_multiply(q[:-1], q[1:]))
    assert np.allclose(prod, R[:-1] @ R[1:], atol=1e-12)


def test_sensor_model_inverts_exactly():
    """compensate_wrench undoes the synthetic sensor: rotation, weight, bias, sign, lever arm."""
    from impedance_pbd.logs._frames import compensate_wrench

    rng = np.random.default_rng(2)
    n = 20
    q = rng.normal(size=(n, 4))
    R = quat_to_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))
    f = rng.normal(size=(n, 3)) * 5
    g = np.array([0, 0, -9.81])
    b = np.array([0.3, -0.2, 0.1])
    m = 0.4
    r = np.array([0.0, 0.0, 0.12])
    F_s = b + m * np.einsum("nji,j->ni", R, g) - np.einsum("nji,nj->ni", R, f)
    F_c = -np.einsum("nji,nj->ni", R, f)
    T_s = np.cross(r, F_c)  # contact force applied at r, no other moment
    force, torque = compensate_wrench(F_s, R, -1, b, m, g, T_s, None, r)
    assert np.allclose(force, f, atol=1e-12)
    assert np.allclose(torque, 0.0, atol=1e-12)


@pytest.fixture(scope="module")
def bag(tmp_path_factory, demo):
    return write_recording(demo[0], tmp_path_factory.mktemp("bag") / "d.bag", "ros1", SPEC)


def test_topics_listing(bag):
    infos = {ti.topic: ti for ti in list_topics(bag)}
    assert infos[SPEC.wrench_topic].msgtype == "geometry_msgs/msg/WrenchStamped"
    assert infos[SPEC.pose_topic].rate_hz == pytest.approx(500, rel=0.01)
    assert infos[SPEC.wrench_topic].frames == ("ft_sensor",)


@pytest.mark.parametrize("opts,match", [
    (OPTS.replace(pose_topic="/nope"), r"no topic '/nope' in the bag"),
    (OPTS.replace(pose_topic=SPEC.wrench_topic), r"WrenchStamped, which cannot give a pose"),
    (OPTS.replace(frames=("world", "tool")), r"frame 'world' does not exist"),
    (SourceOptions(pose_topic=SPEC.pose_topic), r"a bag needs --wrench-topic"),
])
def test_bad_bag_input(bag, opts, match):
    with pytest.raises(InputError, match=match):
        read_source(bag, opts)


def test_no_overlap_and_gap(tmp_path, demo):
    """Streams that do not overlap, or a dropout in one: one line naming it."""
    from impedance_pbd.logs import Stream, align_streams

    a = Stream("/pose", np.arange(100) * 0.002, {"position": np.zeros((100, 3))})
    b = Stream("/wrench", 1.0 + np.arange(100) * 0.001, {"force": np.zeros((100, 3))})
    with pytest.raises(InputError, match="do not overlap.*/pose: 0-0.198 s"):
        align_streams([a, b])
    t = np.arange(400) * 0.001
    t[200:] += 0.01
    c = Stream("/wrench", t, {"force": np.zeros((400, 3))})
    with pytest.raises(InputError, match=r"/wrench: a gap of 0.011 s .* after t = 0.199"):
        align_streams([Stream("/pose", np.arange(300) * 0.002,
                              {"position": np.zeros((300, 3))}), c])


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "impedance_pbd.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


def test_cli_topics_convert_and_errors(tmp_path, bag):
    r = _cli("topics", bag)
    assert r.returncode == 0 and SPEC.pose_topic in r.stdout and "500.00 Hz" in r.stdout
    out = tmp_path / "demo.csv"
    common = ["--pose-topic", SPEC.pose_topic, "--wrench-topic", SPEC.wrench_topic,
              "--force-is-reaction", "--sensor-rotation", ",".join(map(str,
                                                                      SPEC.sensor_rotation)),
              "--tool-mass", SPEC.tool_mass, "--bias", "auto", "--free-motion", "0:1.5"]
    r = _cli("convert", bag, "--out", out, *common, "--save-profile", tmp_path / "p.toml")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "demo.report.json").read_text())
    assert rep["force_sign"] == -1 and rep["frames"]["wrench"] == "sensor"
    assert "largest gap" in r.stdout and "bias auto" in r.stdout
    assert read_log(out).orientation is not None
    r = _cli("convert", bag, "--out", tmp_path / "again.csv", "--profile", tmp_path / "p.toml")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "again.csv").read_bytes() == out.read_bytes()
    for extra, needle in ((["--pose-topic", "/x"], "no topic '/x'"),
                          (["--pose-topic", SPEC.wrench_topic], "cannot give a pose"),
                          (["--frames", "map:tool"], "frame 'map' does not exist")):
        r = _cli("convert", bag, "--out", tmp_path / "bad.csv", *common, *extra)
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr
        assert not (tmp_path / "bad.csv").exists()


def test_plan_from_a_bag_and_mcap_round_trip(tmp_path, bag):
    """plan SOURCE in one command; the MCAP export read back reproduces plan.csv to 1e-12."""
    from impedance_pbd.pipeline import read_plan_csv
    from impedance_pbd.pipeline._plan import read_plan_mcap

    out = tmp_path / "plan"
    r = _cli("plan", bag, "--out", out, "--pose-topic", SPEC.pose_topic, "--wrench-topic",
             SPEC.wrench_topic, "--force-is-reaction", "--sensor-rotation",
             ",".join(map(str, SPEC.sensor_rotation)), "--tool-mass", SPEC.tool_mass,
             "--bias", "auto", "--free-motion", "0:1.5", "--robot", "franka")
    assert r.returncode == 0, r.stderr
    meta = json.loads((out / "plan.json").read_text())
    assert meta["robot"] == "franka" and meta["frame_id"] == "base"
    assert meta["free_gains"]["inertia_scaling"] is None
    assert "orientation" in meta["series"]
    con = [p for p in meta["phases"] if p["kind"] == "constrained"]
    assert con and con[0]["translational_stiffness"][2] == pytest.approx(150.0)
    # K = R diag(k) R^T in the phase's frame, z along the contact normal
    Rm = quat_to_matrix(np.asarray(con[0]["frame_quaternion"]))
    K = np.asarray(meta["series"]["stiffness"][con[0]["start_index"]])
    assert np.allclose(Rm @ np.diag(con[0]["translational_stiffness"]) @ Rm.T, K, atol=1e-9)
    assert np.allclose(Rm[:, 2], meta["contacts"][0]["normal"], atol=1e-9)
    csv = read_plan_csv(out / "plan.csv", out / "plan.json")
    mc = read_plan_mcap(out / "plan_mcap")
    for name in ("t", "setpoint", "setpoint_velocity", "stiffness", "damping", "orientation"):
        assert np.max(np.abs(getattr(mc, name) - getattr(csv, name))) <= 1e-12, name
    assert np.array_equal(mc.phase, csv.phase)
    yaml_text = (out / "plan_gains.yaml").read_text()
    from ruamel.yaml import YAML

    y = YAML(typ="safe").load(yaml_text)
    assert y["robot"] == "franka" and len(y["phases"]) == len(meta["phases"])
    assert y["phases"][1]["translational_stiffness"] == con[0]["translational_stiffness"]


@pytest.mark.parametrize("fmt", ["ros1", "mcap"])
@pytest.mark.parametrize("capacity", [0, 1000, 10**6])
def test_bulk_decoding_into_preallocated_arrays(tmp_path, demo, fmt, capacity):
    """Blocks decoded into arrays sized from the bag's count (too small: grown; too large:
    trimmed) give exactly what rosbags' deserializer gives message by message."""
    from impedance_pbd.logs._ros import _Fixed, _slow, _topic, open_bag

    path = tmp_path / ("d.bag" if fmt == "ros1" else "d")
    write_recording(demo[0], path, fmt, SPEC)
    with open_bag(path) as reader:
        for topic, nv in ((SPEC.pose_topic, 7), (SPEC.wrench_topic, 6)):
            conns, msgtype = _topic(reader, topic, path, (
                "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/WrenchStamped"), "x")
            acc = _Fixed(reader.is2, nv, capacity, keep_recv=True, block=777)
            for _c, ts, raw in reader.messages(connections=conns):
                assert acc.add(ts, raw)
            st, rv, vals, frame = acc.finish(reader, msgtype)
            st0, rv0, vals0, frames0 = _slow(reader, conns, msgtype)
            assert st.size == st0.size > 1000
            assert np.array_equal(st, st0) and np.array_equal(rv, rv0)
            assert np.array_equal(vals, vals0) and {frame} == frames0
            assert vals.shape == (st.size, nv) and vals.flags.c_contiguous


def test_seconds_in_place_and_column_major_alignment():
    """Stamps become seconds over their own buffer, bit for bit; column-major signals hold
    the same values as row-major ones and give contiguous columns."""
    from impedance_pbd.logs._align import Stream, align_streams
    from impedance_pbd.logs._source import _seconds

    rng = np.random.default_rng(3)
    st = np.cumsum(rng.integers(900_000, 1_100_000, 200_000)) + 1_700_000_000_000_000_000
    origin = int(st[0]) - 12_345
    ref = (st - origin) * 1e-9
    ro = st.copy()
    ro.setflags(write=False)
    assert np.array_equal(_seconds(ro, origin), ref) and np.array_equal(ro, st)  # not written
    buf = st.copy()
    sec = _seconds(buf, origin)
    assert np.array_equal(sec, ref) and np.shares_memory(sec, buf)
    q = rng.normal(size=(sec.size, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    s = Stream("s", sec, {"orientation": q, "torque": rng.normal(size=(sec.size, 3))})
    t1, v1, _ = align_streams([s])
    t2, v2, _ = align_streams([s], columns=("orientation", "torque"))
    assert np.array_equal(t1, t2)
    for k in ("orientation", "torque"):
        assert np.array_equal(v1[k], v2[k])
        assert v1[k].flags.c_contiguous and v2[k].flags.f_contiguous
        assert all(v2[k][:, j].flags.c_contiguous for j in range(v2[k].shape[1]))
