"""The node under input that used to stop it: a parameter naming a FIFO, a robot slow to load.
The event loop keeps answering (`/diagnostics` goes on at 1 Hz), the set is answered with the
reason, and SIGTERM ends the node within a second."""

import os
import signal
import time


def chain_urdf(n):
    """A serial chain of n revolute joints; only the last link has mass, so that the default
    sensitivity parameters (every link mass) are one topic, not n."""
    parts = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, n + 1):
        inertial = ('<inertial><mass value="1"/><origin xyz="0.05 0 0"/>'
                    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>') if i == n else ""
        parts.append(f'<link name="l{i}">{inertial}</link>')
        parts.append(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     f'<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def test_slow_or_blocking_robots_never_stop_the_node(start_node, domain, tmp_path):
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    chain = tmp_path / "chain.urdf"
    chain.write_text(chain_urdf(2200))
    node = start_node()
    rclpy.init()
    try:
        probe = rclpy.create_node("loopdyn_probe")
        stamps = []
        probe.create_subscription(DiagnosticArray, "/diagnostics", lambda m: stamps.append(time.monotonic()), 10)
        cli = probe.create_client(SetParameters, "/loopdyn/set_parameters")
        assert cli.wait_for_service(timeout_sec=20)
        deadline = time.monotonic() + 20
        while not stamps and time.monotonic() < deadline:
            rclpy.spin_once(probe, timeout_sec=0.1)
        assert stamps, "no /diagnostics"

        def set_(name, value):
            req = SetParameters.Request(parameters=[Parameter(name, Parameter.Type.STRING, value).to_parameter_msg()])
            fut = cli.call_async(req)
            start = time.monotonic()
            rclpy.spin_until_future_complete(probe, fut, timeout_sec=30)
            assert fut.done(), f"no answer to {name}={value}"
            return fut.result().results[0], time.monotonic() - start

        # A FIFO would block a read forever: refused at once, with the reason.
        r, took = set_("urdf_path", str(fifo))
        assert not r.successful and "not a regular file" in r.reason, r.reason
        assert took < 5, took
        # A long chain (2200 joints) takes seconds to check: /diagnostics goes on meanwhile.
        before = len(stamps)
        t0 = time.monotonic()
        r, took = set_("urdf_path", str(chain))
        during = [s for s in stamps[before:] if s >= t0]
        # (Were loading on the event loop, none would arrive during it.)
        assert len(during) >= int(took) - 1, (took, during)
        assert r.successful or "longer than" in r.reason, r.reason
        probe.destroy_node()
    finally:
        rclpy.shutdown()
    start = time.monotonic()
    assert node.stop(signal.SIGTERM) == 0
    assert time.monotonic() - start < 1.0


def test_a_parameter_sequence_never_ends_the_node(bags, start_node, replay, domain):
    """A geometric sensitivity on an explicit closure, a URDF that fails to load, a mass: each
    answered, the node alive and answering joint states after them."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from conftest import REPO

    node = start_node("-p", f"urdf_path:={REPO / 'urdf' / 'five_link_explicit.urdf'}")
    rclpy.init()
    try:
        probe = rclpy.create_node("loopdyn_probe")
        cli = probe.create_client(SetParameters, "/loopdyn/set_parameters")
        assert cli.wait_for_service(timeout_sec=20)

        def set_(param):
            fut = cli.call_async(SetParameters.Request(parameters=[param.to_parameter_msg()]))
            rclpy.spin_until_future_complete(probe, fut, timeout_sec=30)
            assert fut.done()
            return fut.result().results[0]

        r = set_(Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY, ["joint3/origin_y"]))
        assert r.successful, r.reason
        r = set_(Parameter("urdf_path", Parameter.Type.STRING, "/nonexistent.urdf"))
        assert not r.successful and "nonexistent" in r.reason, r.reason
        r = set_(Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY, ["link5/mass"]))
        assert r.successful, r.reason
        probe.destroy_node()
    finally:
        rclpy.shutdown()
    assert node.proc.poll() is None, node.output()
    summary, rec = replay(bags / "traj17_actuated")
    assert len(rec["/loopdyn/torques"]) > 0 and "/loopdyn/torque_sensitivity/link5/mass" in rec
    assert node.proc.poll() is None, node.output()


def test_a_stopped_and_continued_node_exits_for_a_respawn(start_node, domain):
    """SIGSTOP then SIGCONT ends RustDDS's threads (their poll returns EINTR): the node cannot
    get back into the graph, so it says why and exits non-zero within 2 s, for a launch
    file's respawn to restart it."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    for pause in (0.3, 2.0):
        node = start_node()
        rclpy.init()
        try:
            probe = rclpy.create_node("loopdyn_probe")
            seen = []
            probe.create_subscription(DiagnosticArray, "/diagnostics", lambda m: seen.append(m), 10)
            deadline = time.monotonic() + 20
            while not seen and time.monotonic() < deadline:
                rclpy.spin_once(probe, timeout_sec=0.1)
            assert seen, "no /diagnostics"
            probe.destroy_node()
        finally:
            rclpy.shutdown()
        node.proc.send_signal(signal.SIGSTOP)
        time.sleep(pause)
        node.proc.send_signal(signal.SIGCONT)
        start = time.monotonic()
        while node.proc.poll() is None and time.monotonic() - start < 10:
            time.sleep(0.05)
        assert node.proc.poll() is not None, "still running, cut off from DDS"
        assert time.monotonic() - start < 2.0 + 1.0, time.monotonic() - start
        assert node.proc.returncode != 0
        assert "DDS has stopped" in node.output(), node.output()


def test_a_gravity_set_at_run_time_is_what_runs(bags, start_node, replay, domain):
    """Set gravity to the Moon's: get_parameters shows it, and the torques follow it. Checked
    without loopdyn: between two replays of one bag, τ_c changes by Wᵀ (G(q; g_moon) −
    G(q; g_earth)), Pinocchio's generalized gravity of the open tree."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import numpy as np
    import rclpy
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter

    from reference import TREE, W, FiveLinkTree, closed

    # q̈ = 0: every answer depends on its own message alone, whatever either replay lost.
    start_node("-p", "acceleration_source:=zero")
    _, before = replay(bags / "traj17_actuated")
    moon = [0.0, 0.0, -1.62]
    rclpy.init()
    try:
        probe = rclpy.create_node("loopdyn_probe")

        def call(srv, name, req):
            cli = probe.create_client(srv, f"/loopdyn/{name}")
            assert cli.wait_for_service(timeout_sec=20)
            fut = cli.call_async(req)
            rclpy.spin_until_future_complete(probe, fut, timeout_sec=30)
            return fut.result()

        r = call(SetParameters, "set_parameters",
                 SetParameters.Request(parameters=[Parameter("gravity", Parameter.Type.DOUBLE_ARRAY, moon).to_parameter_msg()]))
        assert r.results[0].successful, r.results[0].reason
        got = call(GetParameters, "get_parameters", GetParameters.Request(names=["gravity"])).values[0]
        assert list(got.double_array_value) == moon
        probe.destroy_node()
    finally:
        rclpy.shutdown()
    _, after = replay(bags / "traj17_actuated")
    ref = FiveLinkTree()
    moon_model = ref.model.copy()
    moon_model.gravity.linear = np.array(moon)

    first = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in before["/loopdyn/torques"]}
    compared = 0
    for _, m in after["/loopdyn/torques"]:
        key = (m.header.stamp.sec, m.header.stamp.nanosec)
        if key not in first:
            continue
        q, _, _ = closed(list(m.position), [0, 0, 0], [0, 0, 0])
        # Pinocchio's RNEA at q̇ = q̈ = 0: the generalized gravity of the open tree.
        zero = np.zeros(len(TREE))
        want = W.T @ (ref.tau(q, zero, zero, moon_model) - ref.tau(q, zero, zero))
        got = np.array(m.effort) - np.array(first[key].effort)
        assert np.allclose(got, want, atol=1e-9 * max(1.0, float(np.abs(want).max()))), (key, got, want)
        compared += 1
    assert compared > 1000, compared


def test_a_set_is_all_or_nothing_and_get_shows_what_runs(start_node, domain):
    """An atomic set is checked as a whole (each value together with the ones before it); a
    plain set value by value. Either way get_parameters shows what runs: the robot's name on
    /diagnostics and its sensitivity topics."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    from pathlib import Path

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
    from rclpy.parameter import Parameter

    urdf = Path(__file__).resolve().parent.parent / "urdf"
    start_node()
    rclpy.init()
    try:
        probe = rclpy.create_node("loopdyn_probe")
        robots = []
        probe.create_subscription(DiagnosticArray, "/diagnostics",
                                  lambda m: robots.append(m.status[0].hardware_id), 10)

        def call(srv, name, req):
            cli = probe.create_client(srv, f"/loopdyn/{name}")
            assert cli.wait_for_service(timeout_sec=20)
            fut = cli.call_async(req)
            rclpy.spin_until_future_complete(probe, fut, timeout_sec=30)
            assert fut.done(), name
            return fut.result()

        def params(*pairs):
            out = []
            for name, value in pairs:
                kind = Parameter.Type.STRING if isinstance(value, str) else Parameter.Type.STRING_ARRAY
                out.append(Parameter(name, kind, value).to_parameter_msg())
            return out

        def shown():
            v = call(GetParameters, "get_parameters",
                     GetParameters.Request(names=["urdf_path", "sensitivity_parameters"])).values
            return v[0].string_value, list(v[1].string_array_value)

        def running():
            """The robot on /diagnostics once it has settled, and the sensitivity topics."""
            deadline = time.monotonic() + 10
            robots.clear()
            while len(robots) < 2 and time.monotonic() < deadline:
                rclpy.spin_once(probe, timeout_sec=0.1)
            topics = {t for t, _ in probe.get_topic_names_and_types()
                      if t.startswith("/loopdyn/torque_sensitivity/")}
            return robots[-1], topics

        def wait_for_topics(want):
            # Appear in the graph: rclpy's graph keeps a removed topic for a while.
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                rclpy.spin_once(probe, timeout_sec=0.1)
                if want <= running()[1]:
                    return
            assert want <= running()[1], running()[1]

        start = shown()
        assert start[0].endswith("five_link.urdf") and "link5/mass" in start[1]
        # Atomic, and link5 is not a link of two_link: refused as a whole, nothing changes.
        r = call(SetParametersAtomically, "set_parameters_atomically", SetParametersAtomically.Request(
            parameters=params(("urdf_path", str(urdf / "two_link.urdf")), ("sensitivity_parameters", ["link5/mass"])))).result
        assert not r.successful and "link5" in r.reason, r.reason
        assert shown() == start
        assert running()[0] == "five_link"
        # Atomic and consistent as a whole: both run.
        r = call(SetParametersAtomically, "set_parameters_atomically", SetParametersAtomically.Request(
            parameters=params(("urdf_path", str(urdf / "four_bar.urdf")), ("sensitivity_parameters", ["coupler/mass"])))).result
        assert r.successful, r.reason
        assert shown() == (str(urdf / "four_bar.urdf"), ["coupler/mass"])
        wait_for_topics({"/loopdyn/torque_sensitivity/coupler/mass"})
        assert running()[0] == "four_bar"
        # Value by value: each is checked against the values applied before it.
        rs = call(SetParameters, "set_parameters", SetParameters.Request(
            parameters=params(("urdf_path", str(urdf / "two_link.urdf")), ("sensitivity_parameters", ["rocker/mass"])))).results
        assert not rs[0].successful and "coupler" in rs[0].reason, rs[0].reason
        assert rs[1].successful, rs[1].reason
        assert shown() == (str(urdf / "four_bar.urdf"), ["rocker/mass"])
        rs = call(SetParameters, "set_parameters", SetParameters.Request(
            parameters=params(("sensitivity_parameters", ["link2/mass"]), ("urdf_path", str(urdf / "two_link.urdf"))))).results
        assert not rs[0].successful and "link2" in rs[0].reason, rs[0].reason
        assert not rs[1].successful and "rocker" in rs[1].reason, rs[1].reason
        rs = call(SetParameters, "set_parameters", SetParameters.Request(
            parameters=params(("sensitivity_parameters", ["crank/mass"]), ("urdf_path", str(urdf / "two_link.urdf"))))).results
        assert rs[0].successful, rs[0].reason
        assert not rs[1].successful and "crank" in rs[1].reason, rs[1].reason
        assert shown() == (str(urdf / "four_bar.urdf"), ["crank/mass"])
        wait_for_topics({"/loopdyn/torque_sensitivity/crank/mass"})
        assert running()[0] == "four_bar"
        # An atomic set the parameter store refuses itself (an undeclared name) after the
        # validator accepted its first value: nothing of it runs later.
        r = call(SetParametersAtomically, "set_parameters_atomically", SetParametersAtomically.Request(
            parameters=params(("sensitivity_parameters", ["crank/com_x"]), ("no_such_parameter", "x")))).result
        assert not r.successful
        earth = Parameter("gravity", Parameter.Type.DOUBLE_ARRAY, [0.0, 0.0, -9.81]).to_parameter_msg()
        r = call(SetParameters, "set_parameters", SetParameters.Request(parameters=[earth])).results[0]
        assert r.successful, r.reason
        assert shown() == (str(urdf / "four_bar.urdf"), ["crank/mass"])
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline:
            rclpy.spin_once(probe, timeout_sec=0.1)
        robot, topics = running()
        assert robot == "four_bar" and "/loopdyn/torque_sensitivity/crank/com_x" not in topics, topics
        probe.destroy_node()
    finally:
        rclpy.shutdown()


def test_a_second_publisher_is_refused_until_the_first_falls_silent(start_node, domain):
    """Two publishers on /joint_states, their samples interleaved in stamp order (differentiated
    across, they give accelerations of 1e4 rad/s²): the node follows the first, by GID, and
    answers its samples exactly (Pinocchio's RNEA of the open tree through eq. 9); the
    second's are counted as rejected_other_publisher. Once the first has been silent for
    0.5 s, the second is followed."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import threading

    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    import make_bags
    from conftest import ZERO_LOSS
    from reference import W, FiveLinkTree, closed

    start_node(*ZERO_LOSS)
    names = ["joint1", "joint2", "joint4"]
    rclpy.init()
    try:
        node = rclpy.create_node("two_publishers")
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000)
        first = node.create_publisher(JointState, "/joint_states", qos)
        second = node.create_publisher(JointState, "/joint_states", qos)
        torques, diagnostics = [], []
        node.create_subscription(JointState, "/loopdyn/torques", torques.append, qos)
        node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinning = threading.Thread(target=executor.spin, daemon=True)
        spinning.start()

        def msg(traj, t):
            q, dq, _ = traj(t)
            m = JointState()
            s = make_bags.stamp(t)
            m.header.stamp.sec, m.header.stamp.nanosec = s.sec, s.nanosec
            m.name = names
            m.position = [float(q[n]) for n in names]
            m.velocity = [float(dq[n]) for n in names]
            return m

        # Until the node answers the first publisher (stamps before the test's).
        deadline = time.monotonic() + 30
        k = 0
        while not torques and time.monotonic() < deadline:
            first.publish(msg(make_bags.traj17, -50 + 0.01 * k))
            k += 1
            time.sleep(0.05)
        assert torques, "no answer"
        time.sleep(0.3)
        torques.clear()
        # 3 s of both, interleaved: the second's stamps 5 ms after the first's.
        ta = [0.01 * k for k in range(300)]
        for t in ta:
            first.publish(msg(make_bags.traj17, t))
            second.publish(msg(make_bags.smooth, t + 0.005))
            time.sleep(0.005)
        during = len(torques)
        # Then the second alone, for 2 s.
        tb = [3.0 + 0.01 * k for k in range(200)]
        for t in tb:
            second.publish(msg(make_bags.smooth, t))
            time.sleep(0.01)
        time.sleep(1.5)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown()

    stamp = lambda m: round(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - make_bags.T0, 6)
    from_first = {round(t, 6) for t in ta}
    ref = FiveLinkTree()
    answered_first = 0
    for m in torques[:during]:
        t = stamp(m)
        assert t in from_first, f"answered a sample of the second publisher, t = {t}"
        q, dq, ddq = closed([t, np.pi / 2 + 2 * t, t], [1.0, 2.0, 1.0], [0, 0, 0])
        want = W.T @ ref.tau(q, dq, ddq)
        np.testing.assert_allclose(m.effort, want, atol=1e-9 * max(1.0, float(np.abs(want).max())))
        answered_first += 1
    assert answered_first >= 290, answered_first
    later = [stamp(m) for m in torques[during:]]
    # The second is followed within 0.5 s (plus scheduling) of the first's silence.
    assert len(later) >= 100, len(later)
    assert min(later) >= 3.0 and min(later) <= 3.0 + 1.0, min(later)
    assert max(abs(e) for m in torques[during:] for e in m.effort) < 100
    d = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
    assert int(d["rejected_other_publisher"]) >= 250, d
    assert int(d["stream_restarts"]) >= 1, d


def test_faults_mid_stream_leave_the_node_answering(bags, start_node, replay, domain, tmp_path):
    """Fault injection: the publisher killed mid-stream and a new one started; a storm of
    parameter sets while a bag plays; robot_description churned between two robots. The node
    never dies, publishes nothing non-finite, and afterwards answers a whole bag exactly
    (test_node's check against Pinocchio, zero loss)."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    import math
    import subprocess
    import sys
    import threading

    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from conftest import REPO, ZERO_LOSS
    from reference import FIVE_LINK
    from test_node import backward, check_stream

    def finite(rec):
        for topic, msgs in rec.items():
            if topic == "/diagnostics":
                continue
            for _, m in msgs:
                assert all(math.isfinite(x) for x in [*m.position, *m.velocity, *m.effort]), topic

    node = start_node("-p", "urdf_path:=", *ZERO_LOSS)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rclpy.init()
    try:
        probe = rclpy.create_node("fault_injector")
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        description = probe.create_publisher(String, "robot_description", latched)
        # robot_description churn: five-link, four-bar, ... 20 times, 50 ms apart, ending on the five-link.
        texts = [FIVE_LINK.read_text(), (REPO / "urdf" / "four_bar.urdf").read_text()]
        for k in range(21):
            description.publish(String(data=texts[k % 2]))
            rclpy.spin_once(probe, timeout_sec=0.05)
        deadline = time.monotonic() + 20
        while node.output().count("loaded from") < 1 and time.monotonic() < deadline:
            rclpy.spin_once(probe, timeout_sec=0.1)
        time.sleep(2)
        assert node.proc.poll() is None, node.output()
        summary, rec = replay(bags / "traj17_actuated")
        finite(rec)
        check_stream(bags, "traj17_actuated", rec, summary, backward)

        # The publisher killed one second into a bag, then a new one.
        killed = subprocess.Popen([sys.executable, str(REPO / "tests" / "replay.py"), str(bags / "traj17_all"),
                                   "--record", str(tmp_path / "killed")], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(4)
        killed.kill()
        killed.wait()
        summary, rec = replay(bags / "traj17_actuated")
        finite(rec)
        check_stream(bags, "traj17_actuated", rec, summary, backward)

        # A storm of parameter sets while a bag plays.
        cli = probe.create_client(SetParameters, "/loopdyn/set_parameters")
        assert cli.wait_for_service(timeout_sec=20)
        storm = [Parameter("gravity", Parameter.Type.DOUBLE_ARRAY, [0.0, 0.0, -1.62]),
                 Parameter("acceleration_source", Parameter.Type.STRING, "central"),
                 Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY, ["link2/mass"]),
                 Parameter("gravity", Parameter.Type.DOUBLE_ARRAY, [0.0, 0.0, -1e308]),
                 Parameter("acceleration_source", Parameter.Type.STRING, "zero"),
                 Parameter("trajectory_sensitivity", Parameter.Type.BOOL, True),
                 Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY, ["link9/mass"]),
                 Parameter("trajectory_sensitivity", Parameter.Type.BOOL, False)]
        answers = []

        def blow():
            for k in range(60):
                fut = cli.call_async(SetParameters.Request(parameters=[storm[k % len(storm)].to_parameter_msg()]))
                while not fut.done():
                    time.sleep(0.005)
                answers.append(fut.result().results[0])

        spinning = True

        def spin():
            while spinning:
                rclpy.spin_once(probe, timeout_sec=0.05)

        spinner = threading.Thread(target=spin)
        spinner.start()
        blower = threading.Thread(target=blow)
        blower.start()
        summary, rec = replay(bags / "traj17_actuated")
        blower.join(120)
        finite(rec)
        assert len(answers) == 60
        # Refused: exactly the gravity of 1e308 and the unknown link, each with its reason.
        for k, a in enumerate(answers):
            assert a.successful == (k % len(storm) not in (3, 6)), (k, a.reason)
            assert a.successful or ("norm at most" in a.reason or "link9" in a.reason), a.reason
        # Back to the defaults, then a whole bag, exactly.
        for p in [Parameter("gravity", Parameter.Type.DOUBLE_ARRAY, [0.0, 0.0, -9.81]),
                  Parameter("acceleration_source", Parameter.Type.STRING, "backward"),
                  Parameter("trajectory_sensitivity", Parameter.Type.BOOL, False),
                  Parameter("sensitivity_parameters", Parameter.Type.STRING_ARRAY,
                            ["link1/mass", "link2/mass", "link3/mass", "link4/mass", "link5/mass"])]:
            fut = cli.call_async(SetParameters.Request(parameters=[p.to_parameter_msg()]))
            deadline = time.monotonic() + 30
            while not fut.done() and time.monotonic() < deadline:
                time.sleep(0.01)
            assert fut.result().results[0].successful, fut.result().results[0].reason
        spinning = False
        spinner.join()
        summary, rec = replay(bags / "traj17_actuated")
        check_stream(bags, "traj17_actuated", rec, summary, backward)
        assert node.proc.poll() is None, node.output()
        probe.destroy_node()
    finally:
        rclpy.shutdown()
