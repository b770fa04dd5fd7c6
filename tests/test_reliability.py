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
