#!/usr/bin/env python3
"""The peer a user would write instead of loopdyn: an rclpy node that computes the five-link
robot's closed-chain torques with Pinocchio (RNEA of the open tree, the paper's eq. 9 for W) and
publishes them on /pin/torques with the input's header. For benches/node_latency.sh."""
import math
import pathlib

import numpy as np
import pinocchio as pin
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

W = np.array([[1, 0, 0], [0, 1, 0], [0, -1, 1], [0, 0, 1], [0, 1, -1]], dtype=float)
TREE = ["joint1", "joint2", "joint3", "joint4", "joint5"]
ACT = ["joint1", "joint2", "joint4"]


def main():
    model = pin.buildModelFromUrdf(str(pathlib.Path(__file__).resolve().parent.parent / "urdf" / "five_link.urdf"))
    data = model.createData()
    joints = [model.joints[model.getJointId(n)] for n in TREE]
    rclpy.init()
    node = rclpy.create_node("pinocchio_peer")
    pub = node.create_publisher(JointState, "/pin/torques", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    prev = {}

    def on_state(msg):
        idx = {n: k for k, n in enumerate(msg.name)}
        qa = np.array([msg.position[idx[n]] for n in ACT])
        va = np.array([msg.velocity[idx[n]] for n in ACT])
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        p = prev.get("s")
        prev["s"] = (t, va)
        if p is None or t <= p[0]:
            return
        aa = (va - p[1]) / (t - p[0])
        q = np.array([qa[0], qa[1], 2 * math.pi - qa[1] + qa[2], qa[2], qa[1] - qa[2]])
        qp = np.zeros(model.nq)
        v, a = np.zeros(model.nv), np.zeros(model.nv)
        for k, j in enumerate(joints):
            qp[j.idx_q:j.idx_q + 2] = math.cos(q[k]), math.sin(q[k])
            v[j.idx_v], a[j.idx_v] = (W @ va)[k], (W @ aa)[k]
        tau = pin.rnea(model, data, qp, v, a)
        out = JointState(header=msg.header, name=ACT, position=list(qa), velocity=list(va))
        out.effort = list(W.T @ np.array([tau[j.idx_v] for j in joints]))
        pub.publish(out)

    node.create_subscription(JointState, "/joint_states", on_state, QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
