#!/usr/bin/env python3
"""Plays a rosbag2 bag's /joint_states with its recorded timing (like `ros2 bag play`) and
records every loopdyn output topic into an MCAP bag. Plain rclpy + rosbags: runs unchanged in a
sourced ROS 2 Jazzy install.

usage: replay.py BAG --record OUT_BAG [--rate R] [--node /loopdyn] [--timeout S] [--topic /joint_states]

Before playing, it publishes probe samples (the bag's first state, stamped long before the bag)
until the node answers, because DDS endpoints can take a second to exchange data after they
match. Outputs stamped before the bag's first stamp (the probes') are not recorded. Exits 2 on
a timeout. Prints a JSON summary on stdout.
"""

import argparse
import json
import pathlib
import shutil
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from diagnostic_msgs.msg import DiagnosticArray

TS = get_typestore(Stores.ROS2_JAZZY)


def to_rclpy(m):
    out = JointState()
    out.header.stamp.sec = int(m.header.stamp.sec)
    out.header.stamp.nanosec = int(m.header.stamp.nanosec)
    out.header.frame_id = m.header.frame_id
    out.name = list(m.name)
    out.position = [float(x) for x in m.position]
    out.velocity = [float(x) for x in m.velocity]
    out.effort = [float(x) for x in m.effort]
    return out


def to_rosbags(msg):
    T = TS.types
    stamp = T["builtin_interfaces/msg/Time"](sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec)
    header = T["std_msgs/msg/Header"](stamp=stamp, frame_id=msg.header.frame_id)
    import numpy as np

    if isinstance(msg, JointState):
        arr = lambda v: np.array(list(v), dtype=np.float64)
        return "sensor_msgs/msg/JointState", T["sensor_msgs/msg/JointState"](
            header=header, name=list(msg.name), position=arr(msg.position), velocity=arr(msg.velocity), effort=arr(msg.effort)
        )
    status = [
        T["diagnostic_msgs/msg/DiagnosticStatus"](
            level=int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
            name=s.name, message=s.message, hardware_id=s.hardware_id,
            values=[T["diagnostic_msgs/msg/KeyValue"](key=kv.key, value=kv.value) for kv in s.values],
        )
        for s in msg.status
    ]
    return "diagnostic_msgs/msg/DiagnosticArray", T["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=status)


def stamp_ns(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--record", required=True)
    ap.add_argument("--rate", type=float, default=1.0)
    ap.add_argument("--node", default="/loopdyn", help="fully-qualified name of the loopdyn node")
    ap.add_argument("--topic", default="/joint_states", help="where to publish the joint states")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--settle", type=float, default=1.5, help="quiet time that ends the recording")
    a = ap.parse_args()

    with Reader(a.bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        if not conns:
            print(f"{a.bag}: no /joint_states", file=sys.stderr)
            return 1
        bag = [(t, TS.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]
    if not bag:
        print(f"{a.bag}: /joint_states is empty", file=sys.stderr)
        return 1
    first_stamp = min(stamp_ns(m) for _, m in bag)

    rclpy.init()
    node = rclpy.create_node("loopdyn_replay")
    # The recorder must keep everything the node sends: at 1 kHz the node's eight or so output
    # topics outpace one Python executor (a few thousand callbacks/s), so the backlog sits in
    # the reader caches until playback ends; a cache smaller than a topic's whole stream drops
    # its oldest samples on a loaded machine (seen: 3 of 1999 with depth 1000).
    qos = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    pub = node.create_publisher(JointState, a.topic, QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE))
    lock = threading.Lock()
    recorded = {}  # topic -> [(receive ns, msg)]
    last_rx = [time.monotonic()]
    subs = {}

    def on_msg(topic):
        def cb(msg):
            with lock:
                if topic != "/diagnostics":
                    last_rx[0] = time.monotonic()
                recorded.setdefault(topic, []).append((time.time_ns(), msg))
        return cb

    def subscribe_outputs():
        for name, types in node.get_topic_names_and_types():
            if name in subs:
                continue
            if name.startswith(a.node + "/") and "sensor_msgs/msg/JointState" in types:
                subs[name] = node.create_subscription(JointState, name, on_msg(name), qos)
            elif name == "/diagnostics" and "diagnostic_msgs/msg/DiagnosticArray" in types:
                subs[name] = node.create_subscription(DiagnosticArray, name, on_msg(name), qos)

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    deadline = time.monotonic() + a.timeout

    def fail(why):
        print(f"replay: timeout: {why}", file=sys.stderr)
        executor.shutdown()
        rclpy.try_shutdown()
        sys.exit(2)

    torques = a.node + "/torques"
    probes = 0
    while True:
        subscribe_outputs()
        with lock:
            answered = bool(recorded.get(torques))
        if answered and "/diagnostics" in subs:
            break
        if time.monotonic() > deadline:
            fail(f"no answer on {torques}")
        probe = to_rclpy(bag[0][1])
        probe.header.stamp.sec = 1
        probe.header.stamp.nanosec = probes * 1_000_000
        pub.publish(probe)
        probes += 1
        time.sleep(0.05)
    time.sleep(0.3)
    subscribe_outputs()

    t_rec0 = bag[0][0]
    start = time.monotonic()
    for t_rec, m in bag:
        due = start + (t_rec - t_rec0) / 1e9 / a.rate
        while True:
            now = time.monotonic()
            if now >= due:
                break
            time.sleep(min(due - now, 0.0005) if due - now > 0.0002 else 0)
        pub.publish(to_rclpy(m))
    played_ns = time.time_ns()

    # Settle: until no output for --settle s, and one /diagnostics after playback has arrived.
    while True:
        subscribe_outputs()
        with lock:
            quiet = time.monotonic() - last_rx[0]
            diag_after = any(rx > played_ns + 1_000_000_000 for rx, _ in recorded.get("/diagnostics", []))
        if quiet > a.settle and diag_after:
            break
        if time.monotonic() > deadline:
            fail("outputs did not settle")
        time.sleep(0.05)

    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()

    out = pathlib.Path(a.record)
    if out.exists():
        shutil.rmtree(out)
    summary = {"played": len(bag), "probes": probes, "topics": {}}
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for topic in sorted(recorded):
            msgs = [(rx, m) for rx, m in recorded[topic] if topic == "/diagnostics" or stamp_ns(m) >= first_stamp]
            if not msgs:
                continue
            msgtype, _ = to_rosbags(msgs[0][1])
            conn = w.add_connection(topic, msgtype, typestore=TS)
            for rx, m in msgs:
                w.write(conn, rx, TS.serialize_cdr(to_rosbags(m)[1], msgtype))
            summary["topics"][topic] = len(msgs)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
