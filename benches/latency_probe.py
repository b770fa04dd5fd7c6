#!/usr/bin/env python3
"""Publishes /joint_states (the five-link robot's actuated joints, stamped with the send time)
at a fixed rate and measures, on TOPIC, the latency (receive time − header stamp), the loss, and
the target process's CPU time per message and resident memory. For benches/node_latency.sh.

usage: latency_probe.py TOPIC PID [--rate HZ] [--count N]"""
import argparse
import json
import math
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def cpu_seconds(pid):
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0


def rss_kib(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("topic")
    ap.add_argument("pid", type=int)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--count", type=int, default=5000)
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("latency_probe")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointState, "/joint_states", qos)
    lat = {}
    lock = threading.Lock()

    def on_out(msg):
        now = time.time_ns()
        with lock:
            lat[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = now - (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    node.create_subscription(JointState, a.topic, on_out, qos)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()

    def state(k):
        t = k / a.rate
        m = JointState(name=["joint1", "joint2", "joint4"])
        m.position = [0.3 * math.sin(t), 1.2 + 0.4 * math.sin(1.3 * t), 0.2 * math.cos(0.7 * t)]
        m.velocity = [0.3 * math.cos(t), 0.52 * math.cos(1.3 * t), -0.14 * math.sin(0.7 * t)]
        ns = time.time_ns()
        m.header.stamp.sec, m.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        return m

    # Warm up until the target answers (DDS can take a second after matching).
    k = 0
    deadline = time.monotonic() + 30
    while not lat and time.monotonic() < deadline:
        pub.publish(state(k))
        k += 1
        time.sleep(0.01)
    time.sleep(0.5)
    with lock:
        lat.clear()
    cpu0, rss0 = cpu_seconds(a.pid), rss_kib(a.pid)
    sent = []
    start = time.monotonic()
    for i in range(a.count):
        due = start + i / a.rate
        # Sleep (not spin) so that the receiving thread gets the GIL promptly.
        while (wait := due - time.monotonic()) > 0:
            time.sleep(wait)
        m = state(k + i)
        sent.append((m.header.stamp.sec, m.header.stamp.nanosec))
        pub.publish(m)
    time.sleep(1.0)
    cpu1, rss1 = cpu_seconds(a.pid), rss_kib(a.pid)
    with lock:
        got = [lat[s] for s in sent if s in lat]
    got.sort()
    q = lambda p: got[min(len(got) - 1, int(p * (len(got) - 1)))] / 1e3 if got else float("nan")
    print(json.dumps({"topic": a.topic, "rate": a.rate, "sent": len(sent), "received": len(got), "lost": len(sent) - len(got),
                      "p50_us": q(0.5), "p99_us": q(0.99), "max_us": got[-1] / 1e3 if got else float("nan"),
                      "cpu_us_per_msg": (cpu1 - cpu0) / len(sent) * 1e6, "rss_kib_start": rss0, "rss_kib_end": rss1}))
    # The executor thread is still spinning: leave without tearing it down under it.
    import os, sys

    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
