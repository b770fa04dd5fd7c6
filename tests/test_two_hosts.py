"""Two "machines": two network namespaces made by this test, joined by a veth pair (addresses
of 10.231.0.0/24 on that link, nothing else in either namespace but its own loopback), the node
in one and rclpy (tests/replay.py) in the other, both with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET.
Discovery and the stream cross the link, as between a robot and a laptop."""

import os
import pathlib
import subprocess
import sys
import time

import numpy as np

from conftest import NODE, REPO, ZERO_LOSS, in_private_netns
from test_node import ACT, backward, bag_inputs, by_stamp, stamp_s
from reference import W, FiveLinkTree, closed, fold_tolerance


def sh(*cmd):
    subprocess.run(cmd, check=True, capture_output=True, text=True)


def test_discovery_and_the_stream_cross_a_link_between_two_hosts(bags, tmp_path, domain):
    assert in_private_netns(), "DDS tests must run in a private network namespace: use tests/run"
    hosts = [subprocess.Popen(["unshare", "-n", "sleep", "600"]) for _ in range(2)]
    node = None
    try:
        own = os.readlink("/proc/self/ns/net")
        deadline = time.monotonic() + 10
        while any(os.readlink(f"/proc/{h.pid}/ns/net") == own for h in hosts):
            assert time.monotonic() < deadline, "the namespaces were not made"
            time.sleep(0.05)
        sh("ip", "link", "add", "ldrobot", "type", "veth", "peer", "name", "ldlaptop")
        for h, dev, addr in zip(hosts, ("ldrobot", "ldlaptop"), ("10.231.0.1/24", "10.231.0.2/24")):
            sh("ip", "link", "set", dev, "netns", str(h.pid))
            inside = ["nsenter", "-t", str(h.pid), "-n"]
            sh(*inside, "ip", "link", "set", "lo", "up")
            sh(*inside, "ip", "addr", "add", addr, "dev", dev)
            sh(*inside, "ip", "link", "set", dev, "up", "multicast", "on")
            sh(*inside, "ip", "route", "add", "224.0.0.0/4", "dev", dev)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
        log = tmp_path / "node.log"
        node = subprocess.Popen(["nsenter", "-t", str(hosts[0].pid), "-n", NODE, "--ros-args", *ZERO_LOSS],
                                stdout=open(log, "w"), stderr=subprocess.STDOUT, env=env)
        out = tmp_path / "rec"
        p = subprocess.run(["nsenter", "-t", str(hosts[1].pid), "-n", sys.executable,
                            str(REPO / "tests" / "replay.py"), str(bags / "traj17_actuated"), "--record", str(out)],
                           capture_output=True, text=True, env=env, timeout=120)
        assert p.returncode == 0, f"replay failed ({p.returncode}): {p.stderr}\n{log.read_text()}"
        assert node.poll() is None, log.read_text()
    finally:
        if node is not None:
            node.terminate()
            node.wait(10)
        for h in hosts:
            h.kill()
            h.wait()

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    rec = {}
    with Reader(out) as r:
        for c, t, raw in r.messages():
            rec.setdefault(c.topic, []).append((t, ts.deserialize_cdr(raw, c.msgtype)))
    # Every answer that crossed the link back, against Pinocchio through eq. 9; nearly all
    # crossed (the recorder's best effort may lose a few on a busy machine).
    inputs = bag_inputs(bags, "traj17_actuated")
    torques = by_stamp(rec["/loopdyn/torques"])
    assert len(torques) >= 0.95 * (len(inputs) - 1), (len(torques), len(inputs))
    ref = FiveLinkTree()
    prev = None
    checked = 0
    for msg in inputs:
        idx = {n: k for k, n in enumerate(msg.name)}
        qa = np.array([msg.position[idx[n]] for n in ACT])
        dqa = np.array([msg.velocity[idx[n]] for n in ACT])
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if prev is not None and key in torques:
            q, dq, ddq = closed(qa, dqa, backward(prev, stamp_s(msg), dqa))
            want = W.T @ ref.tau(q, dq, ddq)
            tol = fold_tolerance(qa[1], qa[2], 1e-9) * max(1.0, np.abs(want).max())
            np.testing.assert_allclose(torques[key].effort, want, rtol=0, atol=tol)
            checked += 1
        prev = (stamp_s(msg), dqa)
    assert checked == len(torques)
    assert "/diagnostics" in rec
