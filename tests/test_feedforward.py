"""Feedforward outputs and the managed node, from rclpy: ~/trajectory → ~/trajectory_with_effort
(against Pinocchio through eq. 8–9, derivatives by numpy's second-order gradient), the effort
command of every answered joint state (inverse dynamics and gravity), and the lifecycle services
and events. Every DDS process runs in the private network namespace of tests/run."""

import math
import os
import subprocess
import time

import numpy as np
import pytest

from conftest import ZERO_LOSS
from reference import TREE, W, FiveLinkTree, closed

ACT = ["joint1", "joint2", "joint4"]


@pytest.fixture
def ros(domain):
    """An rclpy node on the test's domain; yields it, shuts rclpy down after."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy

    rclpy.init()
    node = rclpy.create_node("feedforward_probe")
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown()


def reliable(depth=1000):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=depth)


def spin_until(node, cond, timeout=20.0):
    import rclpy

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        rclpy.spin_once(node, timeout_sec=0.05)
    return cond()


def spin_quiet(node, counts, settle=1.5, timeout=60.0):
    """Spins until `counts()` has not changed for `settle` seconds."""
    import rclpy

    last, since, deadline = counts(), time.monotonic(), time.monotonic() + timeout
    while time.monotonic() < deadline and time.monotonic() - since < settle:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = counts()
        if now != last:
            last, since = now, time.monotonic()


def trajectory_msg(names, times, positions, velocities=None, accelerations=None):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory()
    msg.header.stamp.sec = 7
    msg.header.frame_id = "base_link"
    msg.joint_names = list(names)
    for k, t in enumerate(times):
        p = JointTrajectoryPoint()
        p.positions = [float(x) for x in positions[k]]
        if velocities is not None and velocities[k] is not None:
            p.velocities = [float(x) for x in velocities[k]]
        if accelerations is not None and accelerations[k] is not None:
            p.accelerations = [float(x) for x in accelerations[k]]
        ns = round(t * 1e9)
        p.time_from_start = Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        msg.points.append(p)
    return msg


def test_trajectory_in_efforts_out(start_node, ros, tmp_path):
    """A planned trajectory, positions only on most points (velocities and accelerations from
    them), given velocities and accelerations on one, a passive joint named: every point's
    effort against Pinocchio's tree RNEA through W (eq. 9), passive velocities from the loop
    (eq. 8); a trajectory naming an unknown joint is refused whole and counted; `loopdyn solve
    --trajectory` prints the same efforts."""
    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import JointTrajectory

    start_node()
    got, diags = [], []
    ros.create_subscription(JointTrajectory, "/loopdyn/trajectory_with_effort", got.append, reliable())
    ros.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    pub = ros.create_publisher(JointTrajectory, "/loopdyn/trajectory", reliable(10))
    assert spin_until(ros, lambda: pub.get_subscription_count() > 0 and ros.count_publishers("/loopdyn/trajectory_with_effort") > 0)
    time.sleep(0.5)

    times = np.array([0.0, 0.2, 0.5, 0.55, 0.9, 1.4])
    qa = np.stack([0.3 * np.sin(2 * times), 1.2 + 0.4 * times ** 2, 0.2 + 0.5 * np.cos(times)], axis=1)
    # joint3 (passive) named too, at its loop value.
    q3 = np.array([closed(q, [0, 0, 0], [0, 0, 0])[0][2] for q in qa])
    names = ["joint4", "joint3", "joint1", "joint2"]
    order = [2, None, 0, 1]
    pos = [[q3[k] if i is None else qa[k][i] for i in order] for k in range(len(times))]
    given_v = [None] * len(times)
    given_a = [None] * len(times)
    given_v[3] = [0.1, 0.0, -0.2, 0.3]
    given_a[3] = [1.0, 0.0, 0.5, -0.5]
    msg = trajectory_msg(names, times, pos, given_v, given_a)
    pub.publish(msg)
    assert spin_until(ros, lambda: len(got) == 1)
    out = got[0]
    assert list(out.joint_names) == names and out.header.frame_id == "base_link" and out.header.stamp.sec == 7

    # The reference: numpy's second-order gradient (non-uniform, one-sided at the ends) of the
    # positions, and of the velocities (given where given) for the accelerations.
    dqa = np.gradient(qa, times, axis=0, edge_order=2)
    dqa[3] = [given_v[3][names.index(j)] for j in ACT]
    ddqa = np.gradient(dqa, times, axis=0, edge_order=2)
    ref = FiveLinkTree()
    for k, p in enumerate(out.points):
        v, a = dqa[k], ddqa[k]
        if given_v[k] is not None:
            v = np.array([given_v[k][names.index(j)] for j in ACT])
            a = np.array([given_a[k][names.index(j)] for j in ACT])
        q, dq, ddq = closed(qa[k], v, a)
        tau_c = W.T @ ref.tau(q, dq, ddq)
        eff = dict(zip(names, p.effort))
        np.testing.assert_allclose([eff[j] for j in ACT], tau_c, atol=1e-9)
        assert eff["joint3"] == 0.0
        vel = dict(zip(names, p.velocities))
        np.testing.assert_allclose([vel[j] for j in ACT], v, atol=1e-9)
        if given_v[k] is None:
            np.testing.assert_allclose(vel["joint3"], dq[2], atol=1e-9)
            np.testing.assert_allclose(dict(zip(names, p.accelerations))["joint3"], ddq[2], atol=1e-9)
        np.testing.assert_allclose(list(p.positions), pos[k], atol=0)

    bad = trajectory_msg(["joint1", "joint2", "joint4", "gripper"], [0.0], [[0.1, 1.2, 0.3, 0.0]])
    pub.publish(bad)
    assert spin_until(ros, lambda: any(kv.key == "trajectories_refused" and kv.value == "1"
                                       for d in diags for s in d.status for kv in s.values), timeout=10)
    last = {kv.key: kv.value for kv in diags[-1].status[0].values}
    assert "'gripper' is not a joint" in last["trajectory_refusal"], last
    assert last["trajectories_answered"] == "1"
    assert len(got) == 1

    # The command-line twin, on the same trajectory as YAML.
    lines = ["header:", "  stamp: {sec: 7, nanosec: 0}", "  frame_id: base_link", f"joint_names: [{', '.join(names)}]", "points:"]
    for p in msg.points:
        lines.append(f"- positions: [{', '.join(repr(x) for x in p.positions)}]")
        if len(p.velocities):
            lines.append(f"  velocities: [{', '.join(repr(x) for x in p.velocities)}]")
            lines.append(f"  accelerations: [{', '.join(repr(x) for x in p.accelerations)}]")
        lines.append(f"  time_from_start: {{sec: {p.time_from_start.sec}, nanosec: {p.time_from_start.nanosec}}}")
    yaml_in = tmp_path / "plan.yaml"
    yaml_in.write_text("\n".join(lines) + "\n---\n")
    import yaml

    cli = subprocess.run([os.environ["LOOPDYN_BIN"], "solve", "urdf/five_link.urdf", "--trajectory", str(yaml_in)],
                         capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0, cli.stderr
    docs = [d for d in yaml.safe_load_all(cli.stdout) if d]
    assert len(docs) == 1
    for p, q in zip(docs[0]["points"], out.points):
        np.testing.assert_allclose(p["effort"], list(q.effort), rtol=0, atol=1e-12)
        np.testing.assert_allclose(p["accelerations"], list(q.accelerations), rtol=0, atol=1e-12)
    # Gravity compensation of the same plan: Wᵀ g(q) from Pinocchio at q̇ = q̈ = 0, the motion's
    # velocities still written.
    cli = subprocess.run([os.environ["LOOPDYN_BIN"], "solve", "urdf/five_link.urdf", "--trajectory", str(yaml_in), "--feedforward-mode", "gravity"],
                         capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0, cli.stderr
    docs = [d for d in yaml.safe_load_all(cli.stdout) if d]
    for k, p in enumerate(docs[0]["points"]):
        q, _, _ = closed(qa[k], [0, 0, 0], [0, 0, 0])
        g = W.T @ ref.tau(q, np.zeros(5), np.zeros(5))
        eff = dict(zip(names, p["effort"]))
        np.testing.assert_allclose([eff[j] for j in ACT], g, atol=1e-9)
        np.testing.assert_allclose(p["velocities"], list(out.points[k].velocities), rtol=0, atol=1e-12)


def publish_states(ros, pub, states, dt=0.001, t0=100.0):
    """Publishes joint states (ACT order) stamped dt apart, spinning between them."""
    import rclpy
    from sensor_msgs.msg import JointState

    for k, (q, v) in enumerate(states):
        m = JointState()
        ns = round((t0 + k * dt) * 1e9)
        m.header.stamp.sec, m.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        m.name = list(ACT)
        m.position = [float(x) for x in q]
        m.velocity = [float(x) for x in v]
        pub.publish(m)
        if k % 20 == 0:
            rclpy.spin_once(ros, timeout_sec=0)
        time.sleep(0.0005)


@pytest.mark.parametrize("mode", ["inverse_dynamics", "gravity"])
def test_effort_command_for_an_effort_controller(start_node, ros, mode):
    """effort_command_topic with the controller's joint order: one Float64MultiArray per answered
    joint state, the k-th with the k-th ~/torques. inverse_dynamics: τ_c reordered; gravity:
    Wᵀ g(q) from Pinocchio at q̇ = q̈ = 0 (eq. 8–9)."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    order = ["joint4", "joint1", "joint2"]
    start_node("-p", "effort_command_topic:=/effort_controller/commands", "-p", f"effort_command_joints:=[{','.join(order)}]",
               "-p", f"feedforward_mode:={mode}", *ZERO_LOSS)
    commands, torques = [], []
    ros.create_subscription(Float64MultiArray, "/effort_controller/commands", commands.append, reliable(100000))
    ros.create_subscription(JointState, "/loopdyn/torques", torques.append, reliable(100000))
    pub = ros.create_publisher(JointState, "/joint_states", reliable(100000))
    assert spin_until(ros, lambda: pub.get_subscription_count() > 0 and ros.count_publishers("/effort_controller/commands") > 0
                      and ros.count_publishers("/loopdyn/torques") > 0)
    time.sleep(1.0)
    n = 300
    t = np.arange(n) * 0.001
    states = [([0.2 + 0.3 * s, 1.1 + 0.5 * s, 0.4 - 0.2 * s], [0.3, 0.5, -0.2]) for s in t]
    publish_states(ros, pub, states)
    # Every answer first (however slow the machine), then a quiet spell for any extra.
    spin_until(ros, lambda: len(commands) >= n - 1 and len(torques) >= n - 1, timeout=120)
    spin_quiet(ros, lambda: (len(commands), len(torques)))
    assert len(torques) == n - 1, len(torques)  # the first sample primes the estimator
    assert len(commands) == len(torques)
    ref = FiveLinkTree()
    for c, tq in zip(commands, torques):
        tau = dict(zip(tq.name, tq.effort))
        if mode == "inverse_dynamics":
            expected = [tau[j] for j in order]
            np.testing.assert_allclose(list(c.data), expected, rtol=0, atol=0)
            # Constant velocities: q̈ = 0 by the backward difference too. Pinocchio through eq. 9.
            q, dq, ddq = closed(list(tq.position), list(tq.velocity), [0, 0, 0])
            tau_c = W.T @ ref.tau(q, dq, ddq)
            np.testing.assert_allclose(list(c.data), [tau_c[ACT.index(j)] for j in order], atol=1e-9)
        else:
            q, _, _ = closed(list(tq.position), [0, 0, 0], [0, 0, 0])
            g = W.T @ ref.tau(q, np.zeros(5), np.zeros(5))
            np.testing.assert_allclose(list(c.data), [g[ACT.index(j)] for j in order], atol=1e-9)
            assert np.abs(np.array(c.data) - [tau[j] for j in order]).max() > 1e-3  # not the motion's


def test_effort_command_joints_are_checked(start_node, ros):
    """A passive or unknown joint in effort_command_joints: refused at start-up (exit, with the
    reason) and at run time (the set fails with it; the command keeps its joints)."""
    node = start_node("-p", "effort_command_topic:=/cmd", "-p", "effort_command_joints:=[joint1,joint3]")
    assert node.proc.wait(30) != 0
    assert "'joint3' is a passive joint" in node.output(), node.output()
    node = start_node("-p", "effort_command_joints:=[joint1,joint7]")  # checked without a topic too
    assert node.proc.wait(30) != 0
    assert "'joint7' is not a moving joint" in node.output(), node.output()
    node = start_node("-p", "effort_command_topic:=~/torques")
    assert node.proc.wait(30) != 0
    assert "/loopdyn/torques is one of the node's own topics" in node.output(), node.output()

    from rclpy.parameter import Parameter
    from rcl_interfaces.srv import SetParameters

    start_node("-p", "effort_command_topic:=/cmd")
    cli = ros.create_client(SetParameters, "/loopdyn/set_parameters")
    assert cli.wait_for_service(timeout_sec=20)
    for name, value, why in (("effort_command_joints", ["joint1", "jointX"], "'jointX' is not a moving joint"),
                             ("effort_command_joints", ["joint1", "joint1"], "named twice"),
                             ("effort_command_topic", "/joint_states", "own topics"),
                             ("effort_command_topic", "~/residual", "own topics"),
                             ("effort_command_topic", "~/torque_sensitivity/link2/mass", "own topics"),
                             ("feedforward_mode", "static", "not one of inverse_dynamics, gravity")):
        ty = Parameter.Type.STRING_ARRAY if isinstance(value, list) else Parameter.Type.STRING
        fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name, ty, value).to_parameter_msg()]))
        import rclpy

        rclpy.spin_until_future_complete(ros, fut, timeout_sec=20)
        r = fut.result().results[0]
        assert not r.successful and why in r.reason, r.reason


def test_managed_node_lifecycle(start_node, ros, tmp_path):
    """lifecycle:=true: unconfigured with no robot or outputs; configure fails for a missing
    URDF (success false, still unconfigured, the reason logged), succeeds after urdf_path is
    set; activate subscribes and answers joint states (τ_c against Pinocchio); deactivate stops
    answering; cleanup, configure and activate again, shutdown from active → finalized. Every step on ~/transition_event, as rcl_lifecycle
    publishes it (start → intermediate → goal)."""
    import rclpy
    from lifecycle_msgs.msg import State, Transition, TransitionEvent
    from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
    from rclpy.parameter import Parameter
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState

    node = start_node("-p", "lifecycle:=true", "-p", f"urdf_path:={tmp_path / 'missing.urdf'}", *ZERO_LOSS)
    events, torques = [], []
    ros.create_subscription(TransitionEvent, "/loopdyn/transition_event", events.append, reliable(100))
    ros.create_subscription(JointState, "/loopdyn/torques", torques.append, reliable(100000))

    def call(ty, name, req):
        cli = ros.create_client(ty, f"/loopdyn/{name}")
        assert cli.wait_for_service(timeout_sec=20), name
        fut = cli.call_async(req)
        rclpy.spin_until_future_complete(ros, fut, timeout_sec=30)
        assert fut.done(), name
        return fut.result()

    def state():
        return call(GetState, "get_state", GetState.Request()).current_state

    def change(tid=0, label=""):
        return call(ChangeState, "change_state", ChangeState.Request(transition=Transition(id=tid, label=label))).success

    assert (state().id, state().label) == (State.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
    assert not ros.count_publishers("/loopdyn/torques")
    avail = call(GetAvailableTransitions, "get_available_transitions", GetAvailableTransitions.Request()).available_transitions
    assert sorted((t.transition.id, t.transition.label, t.goal_state.label) for t in avail) == [
        (Transition.TRANSITION_CONFIGURE, "configure", "configuring"), (Transition.TRANSITION_UNCONFIGURED_SHUTDOWN, "shutdown", "shuttingdown")]
    states = call(GetAvailableStates, "get_available_states", GetAvailableStates.Request()).available_states
    assert {s.label for s in states} >= {"unconfigured", "inactive", "active", "finalized", "configuring", "activating"}
    graph = call(GetAvailableTransitions, "get_transition_graph", GetAvailableTransitions.Request()).available_transitions
    edges = {(t.start_state.label, t.transition.id, t.goal_state.label) for t in graph}
    assert len(graph) == len(edges) == 25
    assert {("configuring", 10, "inactive"), ("configuring", 11, "unconfigured"), ("activating", 32, "errorprocessing"),
            ("errorprocessing", 60, "unconfigured"), ("active", 7, "shuttingdown")} <= edges
    assert not change(Transition.TRANSITION_ACTIVATE)

    assert spin_until(ros, lambda: ros.count_publishers("/loopdyn/transition_event") > 0)
    time.sleep(0.5)
    assert not change(Transition.TRANSITION_CONFIGURE)
    assert state().label == "unconfigured"
    assert "missing.urdf" in node.output(), node.output()

    fut = ros.create_client(SetParameters, "/loopdyn/set_parameters")
    assert fut.wait_for_service(timeout_sec=20)
    f = fut.call_async(SetParameters.Request(parameters=[Parameter("urdf_path", Parameter.Type.STRING, "urdf/five_link.urdf").to_parameter_msg()]))
    rclpy.spin_until_future_complete(ros, f, timeout_sec=30)
    assert f.result().results[0].successful, f.result().results[0].reason
    assert change(label="configure")
    assert state().label == "inactive"
    assert spin_until(ros, lambda: ros.count_publishers("/loopdyn/torques") > 0)
    assert change(Transition.TRANSITION_ACTIVATE)
    assert state().label == "active"

    pub = ros.create_publisher(JointState, "/joint_states", reliable(100000))
    assert spin_until(ros, lambda: pub.get_subscription_count() > 0)
    time.sleep(1.0)
    states = [([0.1 + 0.2 * k * 1e-3, 1.3, 0.5], [0.2, 0.0, 0.0]) for k in range(50)]
    publish_states(ros, pub, states)
    spin_until(ros, lambda: len(torques) >= 49, timeout=120)
    spin_quiet(ros, lambda: len(torques))
    assert len(torques) == 49
    ref = FiveLinkTree()
    for m in torques[::7]:
        q, dq, ddq = closed(list(m.position), list(m.velocity), [0, 0, 0])
        np.testing.assert_allclose(list(m.effort), W.T @ ref.tau(q, dq, ddq), atol=1e-9)

    assert change(Transition.TRANSITION_DEACTIVATE)
    assert state().label == "inactive"
    # (rclpy's graph keeps a RustDDS endpoint for a while after it is gone: not checked here.)
    time.sleep(0.5)
    publish_states(ros, pub, states, t0=200.0)
    spin_quiet(ros, lambda: len(torques), settle=1.0)
    assert len(torques) == 49
    assert change(label="cleanup")
    assert state().label == "unconfigured"
    assert change(label="configure") and change(label="activate")
    assert state().label == "active"
    assert change(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert state().label == "finalized"
    assert not change(Transition.TRANSITION_CONFIGURE)

    spin_quiet(ros, lambda: len(events), settle=0.5)
    seen = [(e.start_state.label, e.goal_state.label) for e in events]
    assert seen == [
        ("unconfigured", "configuring"), ("configuring", "unconfigured"),
        ("unconfigured", "configuring"), ("configuring", "inactive"),
        ("inactive", "activating"), ("activating", "active"),
        ("active", "deactivating"), ("deactivating", "inactive"),
        ("inactive", "cleaningup"), ("cleaningup", "unconfigured"),
        ("unconfigured", "configuring"), ("configuring", "inactive"),
        ("inactive", "activating"), ("activating", "active"),
        ("active", "shuttingdown"), ("shuttingdown", "finalized"),
    ], seen
    ids = [e.transition.id for e in events]
    assert ids == [1, 11, 1, 10, 3, 30, 4, 40, 2, 20, 1, 10, 3, 30, 7, 50], ids
    assert node.proc.poll() is None
