"""The release node in a ROS 2 Jazzy graph, driven by rosbag2 bags through tests/replay.py
(real rclpy), every recorded message checked against values computed here without loopdyn:
Pinocchio's RNEA of the open tree, the paper's eq. 9 and appendix T[4]."""

import math
import signal
import time

import numpy as np
import pytest

import make_bags
from conftest import ZERO_LOSS
from reference import W, FiveLinkTree, closed, fold_tolerance, t4

ACT = ["joint1", "joint2", "joint4"]
TREE = ["joint1", "joint2", "joint3", "joint4", "joint5"]
MASSES = [f"link{i}/mass" for i in range(1, 6)]


def stamp_s(m):
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def by_stamp(msgs):
    return {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in msgs}


def bag_inputs(bags, name):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bags / name) as r:
        return [ts.deserialize_cdr(raw, c.msgtype) for c, _, raw in r.messages()]


def last_diagnostics(rec):
    msgs = rec["/diagnostics"]
    values = {kv.key: kv.value for kv in msgs[-1][1].status[0].values}
    return values


def check_stream(bags, bag, rec, summary, accel):
    """Every output message of a played bag against Pinocchio + eq. 9 (+ T[4])."""
    inputs = bag_inputs(bags, bag)
    ref = FiveLinkTree()
    torques = by_stamp(rec["/loopdyn/torques"])
    tree = by_stamp(rec["/loopdyn/tree_joint_states"])
    sens = {p: by_stamp(rec[f"/loopdyn/torque_sensitivity/{p}"]) for p in MASSES}
    # Zero loss: every input but the first (which primes the backward difference) has an answer.
    assert len(torques) == len(inputs) - 1 == summary["topics"]["/loopdyn/torques"]
    assert len(tree) == len(torques) and all(len(s) == len(torques) for s in sens.values())
    prev = None
    for msg in inputs:
        idx = {n: k for k, n in enumerate(msg.name)}
        qa = np.array([msg.position[idx[n]] for n in ACT])
        dqa = np.array([msg.velocity[idx[n]] for n in ACT])
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if prev is None:
            assert key not in torques
            prev = (stamp_s(msg), dqa)
            continue
        ddqa = accel(prev, stamp_s(msg), dqa)
        prev = (stamp_s(msg), dqa)
        out = torques[key]
        assert out.header.frame_id == msg.header.frame_id
        assert list(out.name) == ACT
        np.testing.assert_array_equal(out.position, qa)
        np.testing.assert_array_equal(out.velocity, dqa)
        q, dq, ddq = closed(qa, dqa, ddqa)
        tau = ref.tau(q, dq, ddq)
        tol = fold_tolerance(qa[1], qa[2], 1e-9)
        scale = max(1.0, np.abs(tau).max())
        np.testing.assert_allclose(out.effort, W.T @ tau, rtol=0, atol=tol * scale, err_msg=f"tau_c at {key}")
        assert abs(out.effort[2] - t4(np.r_[0, q], np.r_[0, dq], np.r_[0, ddq])) <= tol * scale
        t = tree[key]
        assert list(t.name) == TREE
        np.testing.assert_allclose(np.unwrap(t.position), np.unwrap(q), atol=1e-9)
        np.testing.assert_allclose(t.velocity, dq, atol=tol * 10)
        np.testing.assert_allclose(t.effort, tau, atol=tol * scale * 10)
        for p in MASSES:
            want = W.T @ ref.d_tau_d_mass(p.split("/")[0], q, dq, ddq)
            s = sens[p][key]
            assert list(s.name) == ACT and len(s.position) == 0
            np.testing.assert_allclose(s.effort, want, atol=tol * scale, err_msg=f"d tau_c / d {p} at {key}")
        for m in (out, t, *[sens[p][key] for p in MASSES]):
            assert all(math.isfinite(x) for x in [*m.position, *m.velocity, *m.effort])


def backward(prev, t, dqa):
    return (dqa - prev[1]) / (t - prev[0])


@pytest.mark.parametrize("bag", ["traj17_all", "traj17_actuated", "smooth"])
def test_bag_streams(bags, start_node, replay, bag):
    node = start_node(*ZERO_LOSS)
    summary, rec = replay(bags / bag)
    check_stream(bags, bag, rec, summary, backward)
    d = last_diagnostics(rec)
    assert d["messages_rejected"] == "0", d
    assert float(d["worst_loop_closure_residual"]) < 1e-12
    assert node.stop() == 0


def test_bad_messages_are_counted_and_never_published(bags, start_node, replay):
    start_node()
    summary, rec = replay(bags / "bad")
    d = last_diagnostics(rec)
    want = make_bags.expected_rejects()
    for reason, count in want.items():
        assert d[f"rejected_{reason}"] == str(count), (reason, d)
    assert int(d["messages_rejected"]) == sum(want.values())
    good = 400
    assert len(rec["/loopdyn/torques"]) == good - 1
    for topic, msgs in rec.items():
        for _, m in msgs:
            if hasattr(m, "effort"):
                assert np.isfinite(m.effort).all() and np.isfinite(m.position).all() and np.isfinite(m.velocity).all(), topic


def test_graph_parameters_and_runtime_sensitivity_change(bags, start_node, replay, domain):
    import os

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy
    from rclpy.parameter import Parameter
    from rcl_interfaces.srv import GetParameters, SetParameters, ListParameters

    start_node()
    rclpy.init()
    try:
        probe = rclpy.create_node("loopdyn_probe")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            rclpy.spin_once(probe, timeout_sec=0.1)
            topics = dict(probe.get_topic_names_and_types())
            if ("loopdyn", "/") in probe.get_node_names_and_namespaces() and "/loopdyn/torque_sensitivity/link5/mass" in topics:
                break
        assert ("loopdyn", "/") in probe.get_node_names_and_namespaces()
        assert topics["/loopdyn/torques"] == ["sensor_msgs/msg/JointState"]
        assert topics["/loopdyn/tree_joint_states"] == ["sensor_msgs/msg/JointState"]
        assert topics["/diagnostics"] == ["diagnostic_msgs/msg/DiagnosticArray"]
        for p in MASSES:
            assert topics[f"/loopdyn/torque_sensitivity/{p}"] == ["sensor_msgs/msg/JointState"]

        def call(srv_type, name, req):
            cli = probe.create_client(srv_type, f"/loopdyn/{name}")
            assert cli.wait_for_service(timeout_sec=10), name
            fut = cli.call_async(req)
            rclpy.spin_until_future_complete(probe, fut, timeout_sec=10)
            return fut.result()

        names = call(ListParameters, "list_parameters", ListParameters.Request()).result.names
        for n in ["urdf_path", "robot_description", "gravity", "sensitivity_parameters", "acceleration_source",
                  "joint_states_reliability", "joint_states_depth", "publish_tree_joint_states", "residual_window",
                  "residual_rms_warn", "use_sim_time", "fixed_base", "cut_joints", "locked_joints", "actuated_joints"]:
            assert n in names, n
        got = call(GetParameters, "get_parameters", GetParameters.Request(names=["gravity", "sensitivity_parameters"])).values
        assert list(got[0].double_array_value) == [0.0, 0.0, -9.81]
        assert list(got[1].string_array_value) == MASSES

        def set_(param):
            return call(SetParameters, "set_parameters", SetParameters.Request(parameters=[param.to_parameter_msg()])).results[0]

        bad = set_(Parameter("acceleration_source", Parameter.Type.STRING, "forward"))
        assert not bad.successful and "not one of" in bad.reason
        bad = set_(Parameter("joint_states_depth", Parameter.Type.INTEGER, 5))
        assert not bad.successful and "start-up" in bad.reason
        bad = set_(Parameter("actuated_joints", Parameter.Type.STRING_ARRAY, ["joint1"]))
        assert not bad.successful and "this file is not SDF" in bad.reason, bad.reason
        bad = set_(Parameter("residual_window", Parameter.Type.INTEGER, 0))
        assert not bad.successful and "1 to 100000" in bad.reason
        ok = set_(Parameter("residual_rms_warn", Parameter.Type.DOUBLE, 2.5))
        assert ok.successful, ok.reason
        got = call(GetParameters, "get_parameters", GetParameters.Request(names=["residual_window", "residual_rms_warn"])).values
        assert (got[0].integer_value, got[1].double_value) == (1000, 2.5)
        bad = set_(Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY, ["link9/mass"]))
        assert not bad.successful and "link9" in bad.reason
        bad = set_(Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY, ["joint3/origin_y"]))
        assert not bad.successful and "opens a loop" in bad.reason
        ok = set_(Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY, ["link3/com_x", "link2/mass"]))
        assert ok.successful, ok.reason
        probe.destroy_node()
    finally:
        rclpy.shutdown()
    summary, rec = replay(bags / "traj17_actuated")
    assert "/loopdyn/torque_sensitivity/link3/com_x" in rec and "/loopdyn/torque_sensitivity/link2/mass" in rec
    assert "/loopdyn/torque_sensitivity/link1/mass" not in rec
    # ∂τ_c/∂(link3 com_x): finite difference of Pinocchio's tree torques, through eq. 9.
    import pinocchio as pin

    ref = FiveLinkTree()
    m2 = ref.model.copy()
    jid = m2.getJointId("joint3")
    h = 1e-6
    plus, minus = m2.copy(), m2.copy()
    for mm, d in ((plus, h), (minus, -h)):
        inert = mm.inertias[jid]
        mm.inertias[jid] = pin.Inertia(inert.mass, inert.lever + np.array([d, 0, 0]), inert.inertia)
    for _, m in rec["/loopdyn/torque_sensitivity/link3/com_x"][::50]:
        t = stamp_s(m) - make_bags.T0
        qa, dqa = np.array([t, math.pi / 2 + 2 * t, t]), np.array([1.0, 2.0, 1.0])
        q, dq, ddq = closed(qa, dqa, np.zeros(3))
        fd = W.T @ (ref.tau(q, dq, ddq, plus) - ref.tau(q, dq, ddq, minus)) / (2 * h)
        np.testing.assert_allclose(m.effort, fd, atol=1e-6 * max(1, np.abs(fd).max()) * max(1, fold_tolerance(qa[1], qa[2], 1)))


def test_robot_description_topic(bags, start_node, replay, domain):
    import os

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    node = start_node("-p", "urdf_path:=", *ZERO_LOSS)
    rclpy.init()
    try:
        pub_node = rclpy.create_node("fake_robot_state_publisher")
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = pub_node.create_publisher(String, "robot_description", qos)
        from reference import FIVE_LINK

        pub.publish(String(data=FIVE_LINK.read_text()))
        deadline = time.monotonic() + 20
        while "loaded from" not in node.output() and time.monotonic() < deadline:
            rclpy.spin_once(pub_node, timeout_sec=0.1)
        assert "loaded from /robot_description" in node.output(), node.output()
        summary, rec = replay(bags / "traj17_actuated")
        check_stream(bags, "traj17_actuated", rec, summary, backward)
        pub_node.destroy_node()
    finally:
        rclpy.shutdown()


def test_remap_and_namespace(bags, start_node, replay):
    start_node("-r", "__ns:=/robot", "-r", "joint_states:=/arm/joint_states", "-p", "sensitivity_parameters:=[link2/mass]")
    summary, rec = replay(bags / "smooth", "--node", "/robot/loopdyn", "--topic", "/arm/joint_states")
    assert set(rec) == {"/robot/loopdyn/torques", "/robot/loopdyn/tree_joint_states", "/robot/loopdyn/torque_sensitivity/link2/mass", "/diagnostics"}
    assert len(rec["/robot/loopdyn/torques"]) == 1999


def test_sigterm_leaves_the_graph_within_a_second(start_node, domain):
    import os

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy

    node = start_node()
    rclpy.init()
    try:
        probe = rclpy.create_node("graph_probe")
        deadline = time.monotonic() + 20
        while ("loopdyn", "/") not in probe.get_node_names_and_namespaces() and time.monotonic() < deadline:
            rclpy.spin_once(probe, timeout_sec=0.1)
        assert ("loopdyn", "/") in probe.get_node_names_and_namespaces()
        t0 = time.monotonic()
        assert node.stop(signal.SIGTERM) == 0
        assert time.monotonic() - t0 < 1.0
        while ("loopdyn", "/") in probe.get_node_names_and_namespaces() and time.monotonic() - t0 < 3:
            rclpy.spin_once(probe, timeout_sec=0.05)
        assert ("loopdyn", "/") not in probe.get_node_names_and_namespaces(), "still listed"
        probe.destroy_node()
    finally:
        rclpy.shutdown()


def test_message_definitions_match_jazzy():
    """msg_config/*.msg and *.srv, which src/node/messages.rs mirrors, against the installed Jazzy
    types."""
    import pathlib

    from builtin_interfaces.msg import Duration, Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from lifecycle_msgs.msg import State, Transition, TransitionDescription, TransitionEvent
    from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout, String
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    idl = {"float64": "double", "byte": "octet", "bool": "boolean"}

    def fields(lines):
        out = []
        for line in lines:
            line = line.split("#")[0].strip()
            if not line or "=" in line:
                continue
            ty, name = line.split()
            base = ty[:-2] if ty.endswith("[]") else ty
            base = idl.get(base, base)
            out.append((name, f"sequence<{base}>" if ty.endswith("[]") else base))
        return out

    config = pathlib.Path(__file__).resolve().parent.parent / "msg_config"
    for cls in (JointState, Header, Time, Duration, String, KeyValue, DiagnosticStatus, DiagnosticArray, JointTrajectory,
                JointTrajectoryPoint, MultiArrayDimension, MultiArrayLayout, Float64MultiArray, State, Transition,
                TransitionDescription, TransitionEvent):
        assert fields((config / f"{cls.__name__}.msg").read_text().splitlines()) == list(cls.get_fields_and_field_types().items()), cls.__name__
    for srv in (ChangeState, GetState, GetAvailableStates, GetAvailableTransitions):
        request, response = (config / f"{srv.__name__}.srv").read_text().split("---")
        assert fields(request.splitlines()) == list(srv.Request.get_fields_and_field_types().items()), srv.__name__
        assert fields(response.splitlines()) == list(srv.Response.get_fields_and_field_types().items()), srv.__name__


def test_params_file_and_central_acceleration(bags, start_node, replay):
    """The shipped parameter file, overridden by -p (rcl's precedence): one sample of lag, q̈
    by the three-point central difference of the velocities."""
    start_node("--params-file", "msg_config/loopdyn.yaml", "-p", "acceleration_source:=central", "-p", "publish_tree_joint_states:=false", *ZERO_LOSS)
    summary, rec = replay(bags / "smooth")
    assert "/loopdyn/tree_joint_states" not in rec
    inputs = bag_inputs(bags, "smooth")
    torques = by_stamp(rec["/loopdyn/torques"])
    assert len(torques) == len(inputs) - 2
    ref = FiveLinkTree()
    for k in range(1, len(inputs) - 1, 37):
        m0, m1, m2 = inputs[k - 1], inputs[k], inputs[k + 1]
        v = lambda m: np.array([m.velocity[list(m.name).index(n)] for n in ACT])
        h1, h2 = stamp_s(m1) - stamp_s(m0), stamp_s(m2) - stamp_s(m1)
        ddqa = (h1 * h1 * v(m2) - h2 * h2 * v(m0) + (h2 * h2 - h1 * h1) * v(m1)) / (h1 * h2 * (h1 + h2))
        qa = np.array([m1.position[list(m1.name).index(n)] for n in ACT])
        q, dq, ddq = closed(qa, v(m1), ddqa)
        out = torques[(m1.header.stamp.sec, m1.header.stamp.nanosec)]
        np.testing.assert_allclose(out.effort, W.T @ ref.tau(q, dq, ddq), atol=1e-9 * 50)


def test_live_trajectory_sensitivity_agrees_with_offline(bags, start_node, replay, tmp_path):
    """~/trajectory_sensitivity/<param> on a replayed bag against `loopdyn solve
    --trajectory-sensitivity` on the same states (q̈ by the same backward difference)."""
    import os
    import subprocess

    params = ["link2/mass", "link3/mass"]
    start_node("-p", "trajectory_sensitivity:=true", "-p", f"sensitivity_parameters:=[{','.join(params)}]", *ZERO_LOSS)
    summary, rec = replay(bags / "smooth")
    d = last_diagnostics(rec)
    assert d["trajectory_sensitivity"] == "integrating", d
    inputs = bag_inputs(bags, "smooth")
    rows = ["t," + ",".join(f"{k}:{j}" for k in ("q", "dq", "ddq") for j in ACT)]
    for m0, m1 in zip(inputs, inputs[1:]):
        idx = {n: k for k, n in enumerate(m1.name)}
        q = [m1.position[idx[j]] for j in ACT]
        v = [m1.velocity[idx[j]] for j in ACT]
        v0 = [m0.velocity[list(m0.name).index(j)] for j in ACT]
        a = [(x - y) / (stamp_s(m1) - stamp_s(m0)) for x, y in zip(v, v0)]
        rows.append(",".join(repr(float(x)) for x in [stamp_s(m1), *q, *v, *a]))
    csv = tmp_path / "states.csv"
    csv.write_text("\n".join(rows) + "\n")
    out = subprocess.run([os.environ["LOOPDYN_BIN"], "solve", "urdf/five_link.urdf", "--states", str(csv), "--params", ",".join(params), "--trajectory-sensitivity"],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    header = out[0].split(",")
    offline = {round(float(r.split(",")[0]) * 1e6): dict(zip(header, map(float, r.split(",")))) for r in out[1:]}
    for p in params:
        live = rec[f"/loopdyn/trajectory_sensitivity/{p}"]
        assert len(live) == len(inputs) - 1
        scale = max(max(abs(x) for _, m in live for x in m.position), 1e-9)
        for _, m in live:
            o = offline[round(stamp_s(m) * 1e6)]
            assert list(m.name) == ACT
            for k, j in enumerate(ACT):
                assert abs(m.position[k] - o[f"sigma:{p}:{j}"]) <= 1e-6 * scale, (p, j, stamp_s(m))
                assert abs(m.velocity[k] - o[f"dsigma:{p}:{j}"]) <= 1e-5 * scale * 10, (p, j, stamp_s(m))


def test_bag_tool_gives_what_the_live_node_gave(bags, start_node, replay, tmp_path):
    """`loopdyn bag` on a bag against the live node's recording of the same bag: the same
    topics, types, headers and values (to 1e-12)."""
    import os
    import subprocess

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    trajectory_sensitivity: true\n    sensitivity_parameters: [link2/mass, link3/com_x]\n")
    start_node("--params-file", str(params), *ZERO_LOSS)
    _, live = replay(bags / "smooth")
    out = tmp_path / "offline"
    subprocess.run([os.environ["LOOPDYN_BIN"], "bag", str(bags / "smooth"), str(out), "--params-file", str(params)], check=True, capture_output=True)
    ts = get_typestore(Stores.ROS2_JAZZY)
    offline = {}
    with Reader(out) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        for c, _, raw in r.messages():
            offline.setdefault(c.topic, []).append(ts.deserialize_cdr(raw, c.msgtype))
    assert set(offline) == set(live), (sorted(offline), sorted(live))
    assert types["/loopdyn/torques"] == "sensor_msgs/msg/JointState" and types["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    for topic in live:
        if topic == "/diagnostics":
            continue
        lv = by_stamp(live[topic])
        of = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in offline[topic]}
        assert set(lv) == set(of), topic
        for key, m in lv.items():
            o = of[key]
            assert list(o.name) == list(m.name) and o.header.frame_id == m.header.frame_id
            for field in ("position", "velocity", "effort"):
                a, b = np.asarray(getattr(m, field)), np.asarray(getattr(o, field))
                assert a.shape == b.shape, (topic, field)
                np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(a).max(initial=0)), err_msg=f"{topic} {field} at {key}")
    final = {kv.key: kv.value for kv in offline["/diagnostics"][-1].status[0].values}
    assert final["messages_published"] == "1999" and final["messages_rejected"] == "0"


def test_bag_tool_reads_sqlite3_bags_as_it_reads_mcap_ones(bags, tmp_path):
    """A bag in rosbag2's SQLite 3 storage (the default before Jazzy; written with rosbags from
    the same messages as an MCAP bag): `loopdyn bag` writes the same MCAP output for both, and
    refuses a corrupt .db3 with an error naming the file."""
    import os
    import subprocess

    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    db3 = tmp_path / "smooth_db3"
    with Reader(bags / "smooth") as r, Writer(db3, version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        conns = {}
        for c, t, raw in r.messages():
            if c.topic not in conns:
                conns[c.topic] = w.add_connection(c.topic, c.msgtype, typestore=ts)
            w.write(conns[c.topic], t, raw)
    assert list(db3.glob("*.db3")), list(db3.iterdir())

    def run(bag, out):
        return subprocess.run([os.environ["LOOPDYN_BIN"], "bag", str(bag), str(out)], capture_output=True, text=True)

    def read(bag):
        out = {}
        with Reader(bag) as r:
            for c, t, raw in r.messages():
                m = ts.deserialize_cdr(raw, c.msgtype)
                if c.topic == "/diagnostics":
                    continue
                out.setdefault(c.topic, []).append((t, m.header.stamp.sec, m.header.stamp.nanosec, list(m.name),
                                                    list(m.position), list(m.velocity), list(m.effort)))
        return out

    for bag, out in ((bags / "smooth", tmp_path / "from_mcap"), (db3, tmp_path / "from_db3")):
        p = run(bag, out)
        assert p.returncode == 0, p.stderr
    a, b = read(tmp_path / "from_mcap"), read(tmp_path / "from_db3")
    assert set(a) == set(b) and len(a["/loopdyn/torques"]) == 1999
    for topic in a:
        assert a[topic] == b[topic], topic
    # Every page header of the database overwritten: SQLite's error, with the file, exit 1.
    f = next(db3.glob("*.db3"))
    data = bytearray(f.read_bytes())
    for k in range(4096, len(data), 4096):
        data[k:k + 16] = b"\xff" * 16
    f.write_bytes(bytes(data))
    p = run(db3, tmp_path / "from_corrupt")
    assert p.returncode == 1 and str(f) in p.stderr and "SQLite" in p.stderr, p.stderr


def test_colcon_builds_an_ament_package_whose_node_runs(bags, start_node, replay, tmp_path):
    """package.xml (build type ament_cargo) and Cargo.toml's [package.metadata.ros] under
    colcon-ros-cargo, as in a ROS 2 workspace: `colcon build` installs the node where
    `ros2 run loopdyn loopdyn_node` looks (lib/loopdyn), the URDFs and message config under
    share/loopdyn, the ament index entry; the installed node loads its URDF from there and
    answers a bag. Offline: the crates are the ones the main build fetched."""
    import os
    import pathlib
    import shutil
    import subprocess
    import sys

    from conftest import REPO

    src = tmp_path / "ws" / "src" / "loopdyn"
    files = subprocess.run(["git", "-C", str(REPO), "ls-files"], capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / f, src / f)
    venv_bin = pathlib.Path(sys.executable).parent
    env = dict(os.environ, PATH=f"{venv_bin}:{os.environ['PATH']}", CARGO_NET_OFFLINE="true")
    p = subprocess.run([str(venv_bin / "colcon"), "build"], cwd=tmp_path / "ws", env=env, capture_output=True, text=True, timeout=1500)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    install = tmp_path / "ws" / "install" / "loopdyn"
    for f in ["lib/loopdyn/loopdyn_node", "lib/loopdyn/loopdyn", "share/loopdyn/package.xml", "share/loopdyn/urdf/five_link.urdf",
              "share/loopdyn/msg_config/loopdyn.yaml", "share/ament_index/resource_index/packages/loopdyn"]:
        assert (install / f).is_file(), f"colcon did not install {f}"
    node = start_node(*ZERO_LOSS, exe=str(install / "lib" / "loopdyn" / "loopdyn_node"))
    deadline = time.monotonic() + 10
    while "loaded from" not in node.output() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert f"loaded from {install / 'share/loopdyn/urdf/five_link.urdf'}:" in node.output(), node.output()
    summary, rec = replay(bags / "traj17_actuated")
    check_stream(bags, "traj17_actuated", rec, summary, backward)


def actuated_efforts(msg):
    """The actuated joints' efforts of an input message (ACT order), or None without efforts."""
    if len(msg.effort) == 0:
        return None
    idx = {n: k for k, n in enumerate(msg.name)}
    return np.array([msg.effort[idx[n]] for n in ACT])


def set_parameter(domain, param):
    """Sets one parameter of /loopdyn through its service; the result."""
    import os

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy
    from rcl_interfaces.srv import SetParameters

    rclpy.init()
    try:
        probe = rclpy.create_node("loopdyn_param_probe")
        cli = probe.create_client(SetParameters, "/loopdyn/set_parameters")
        assert cli.wait_for_service(timeout_sec=20)
        fut = cli.call_async(SetParameters.Request(parameters=[param.to_parameter_msg()]))
        rclpy.spin_until_future_complete(probe, fut, timeout_sec=20)
        probe.destroy_node()
        return fut.result().results[0]
    finally:
        rclpy.shutdown()


@pytest.mark.parametrize("accel", ["backward", "central"])
def test_residual_is_measured_effort_minus_torques(bags, start_node, replay, tmp_path, domain, accel):
    """`efforts`: every `~/residual` is the same stamp's measured effort − its `~/torques` (the
    central difference's lag included) and near measured − Pinocchio's τ_c, exactly the
    samples with finite efforts have one, and the rolling RMS on /diagnostics is that of the
    last `residual_window` residuals received (set at start-up, or at run time); `loopdyn bag`
    writes the same."""
    import os
    import subprocess

    from rclpy.parameter import Parameter
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    window, warn = 300, 500.0 if accel == "backward" else 0.0
    params = tmp_path / "p.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    acceleration_source: {accel}\n    residual_window: {window}\n    residual_rms_warn: {warn}\n")
    if accel == "backward":
        start_node("--params-file", str(params), *ZERO_LOSS)
    else:
        start_node("-p", "acceleration_source:=central", *ZERO_LOSS)
        ok = set_parameter(domain, Parameter("residual_window", Parameter.Type.INTEGER, window))
        assert ok.successful, ok.reason
    summary, rec = replay(bags / "efforts")
    inputs = bag_inputs(bags, "efforts")
    by_key = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in inputs}
    torques = by_stamp(rec["/loopdyn/torques"])
    residual = by_stamp(rec["/loopdyn/residual"])
    # Zero loss: every input but those that prime has its torques.
    assert len(torques) == len(inputs) - (1 if accel == "backward" else 2)
    with_efforts = {k for k in torques if (e := actuated_efforts(by_key[k])) is not None and np.isfinite(e).all()}
    assert set(residual) == with_efforts
    # make_bags.measured_effort: 20 messages without efforts, 21 with a NaN, 23 with an Inf.
    assert len(torques) - len(residual) == 64
    ref = FiveLinkTree()
    v = lambda m: np.array([m.velocity[list(m.name).index(n)] for n in ACT])
    keys = sorted(by_key)
    for key, r in residual.items():
        t = torques[key]
        assert r.header.frame_id == t.header.frame_id == "arm" and list(r.name) == ACT
        np.testing.assert_array_equal(r.position, t.position)
        np.testing.assert_array_equal(r.velocity, t.velocity)
        np.testing.assert_allclose(r.effort, actuated_efforts(by_key[key]) - np.asarray(t.effort), rtol=0, atol=1e-12, err_msg=f"at {key}")
    # Against Pinocchio's τ_c of the sample (q̈ by the node's difference), every 37th.
    for key in sorted(residual)[::37]:
        k = keys.index(key)
        m1 = by_key[key]
        m0 = by_key[keys[k - 1]]
        h1 = stamp_s(m1) - stamp_s(m0)
        if accel == "backward":
            ddqa = (v(m1) - v(m0)) / h1
        else:
            m2 = by_key[keys[k + 1]]
            h2 = stamp_s(m2) - stamp_s(m1)
            ddqa = (h1 * h1 * v(m2) - h2 * h2 * v(m0) + (h2 * h2 - h1 * h1) * v(m1)) / (h1 * h2 * (h1 + h2))
        qa = np.array([m1.position[list(m1.name).index(n)] for n in ACT])
        tau = W.T @ ref.tau(*closed(qa, v(m1), ddqa))
        np.testing.assert_allclose(residual[key].effort, actuated_efforts(m1) - tau, rtol=0, atol=1e-9 * max(1.0, np.abs(tau).max()) * 50)

    # The window: the last `window` residuals (the probes replay.py sends first come before).
    d = last_diagnostics(rec)
    assert int(d["residual_samples"]) == window
    assert len(residual) <= int(d["residual_published"]) <= len(residual) + summary["probes"]
    last = np.array([residual[k].effort for k in sorted(residual)[-window:]])
    rms = np.sqrt((last**2).mean(axis=0))
    got = np.array([float(d[f"residual_rms_{j}"]) for j in ACT])
    np.testing.assert_allclose(got, rms, rtol=1e-6)
    # One sample more or less in the window would show.
    shifted = np.sqrt((np.array([residual[k].effort for k in sorted(residual)[-window - 1:-1]]) ** 2).mean(axis=0))
    assert (np.abs(shifted - rms) > 1e-5 * rms).any()
    status = rec["/diagnostics"][-1][1].status[0]
    if warn:
        # joint1's residual is about 1000 N·m, the others' far below 500.
        assert rms[0] > warn and (rms[1:] < warn).all()
        head = "residual RMS above residual_rms_warn (5e2): joint1 "
        assert status.level == 1 and status.message.startswith(head), status.message
        assert float(status.message[len(head):]) == pytest.approx(rms[0], rel=1e-3), status.message
    else:
        assert status.level == 0 and status.message == "ok", status.message

    # Offline, the same residuals and RMS.
    out = tmp_path / "offline"
    subprocess.run([os.environ["LOOPDYN_BIN"], "bag", str(bags / "efforts"), str(out), "--params-file", str(params)], check=True, capture_output=True)
    ts = get_typestore(Stores.ROS2_JAZZY)
    offline = {}
    with Reader(out) as r:
        for c, _, raw in r.messages():
            offline.setdefault(c.topic, []).append(ts.deserialize_cdr(raw, c.msgtype))
    of = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in offline["/loopdyn/residual"]}
    assert set(of) == set(residual)
    for key, m in residual.items():
        np.testing.assert_array_equal(of[key].effort, m.effort)
    final = {kv.key: kv.value for kv in offline["/diagnostics"][-1].status[0].values}
    assert final["residual_published"] == str(len(residual)) and final["residual_samples"] == str(window)
    for j in ACT:
        assert final[f"residual_rms_{j}"] == d[f"residual_rms_{j}"], j
