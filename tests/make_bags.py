#!/usr/bin/env python3
"""Writes the test bags (rosbag2, MCAP) deterministically with rosbags:

  traj17_all       the paper's trajectory 17 (q1 = t, q2 = pi/2 + 2t, q4 = t) at 1 kHz for 2 s,
                   all five joints (passive ones from eq. 8), names in a shuffled order
  traj17_actuated  the same with only the actuated joints 1, 2, 4
  smooth           a smooth trajectory with nonzero accelerations, 1 kHz, 2 s, velocities given
  bad              the smooth trajectory at 200 Hz with bad messages interleaved (see BAD)
  efforts          the smooth bag with measured efforts (see measured_effort): some messages
                   without, some with a NaN or Inf among the actuated joints' efforts

usage: make_bags.py OUTDIR
"""

import math
import pathlib
import sys

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
JointState = TS.types["sensor_msgs/msg/JointState"]
Header = TS.types["std_msgs/msg/Header"]
Time = TS.types["builtin_interfaces/msg/Time"]
T0 = 100.0  # stamps start here (seconds)


def traj17(t):
    q = {"joint1": t, "joint2": math.pi / 2 + 2 * t, "joint4": t}
    dq = {"joint1": 1.0, "joint2": 2.0, "joint4": 1.0}
    q["joint3"] = 2 * math.pi - q["joint2"] + q["joint4"]
    q["joint5"] = q["joint2"] - q["joint4"]
    dq["joint3"] = -dq["joint2"] + dq["joint4"]
    dq["joint5"] = dq["joint2"] - dq["joint4"]
    ddq = {k: 0.0 for k in q}
    return q, dq, ddq


def smooth(t):
    q = {"joint1": 0.3 * math.sin(t), "joint2": 1.2 + 0.4 * math.sin(1.3 * t), "joint4": 0.2 * math.cos(0.7 * t)}
    dq = {"joint1": 0.3 * math.cos(t), "joint2": 0.52 * math.cos(1.3 * t), "joint4": -0.14 * math.sin(0.7 * t)}
    ddq = {"joint1": -0.3 * math.sin(t), "joint2": -0.676 * math.sin(1.3 * t), "joint4": -0.098 * math.cos(0.7 * t)}
    return q, dq, ddq


def stamp(t):
    ns = int(round((T0 + t) * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def joint_state(t, names, q, dq, velocity=True, frame="arm", effort=None):
    return JointState(
        header=Header(stamp=stamp(t), frame_id=frame),
        name=list(names),
        position=np.array([q[n] for n in names], dtype=np.float64),
        velocity=np.array([dq[n] for n in names] if velocity else [], dtype=np.float64),
        effort=np.array([effort[n] for n in names] if effort else [], dtype=np.float64),
    )


def measured_effort(k, t):
    """The efforts of the `efforts` bag's message k at t, by joint name, or None (no efforts).
    They change from sample to sample; joint1's is far off any torque of the five-link robot
    (about 1000 N·m, for a residual RMS above a threshold), the others' near them."""
    if k % 100 == 50:
        return None
    e = {"joint1": 1000.0 + 50 * math.sin(5 * t), "joint2": 3 * math.cos(2 * t) + t, "joint4": -2 + 0.5 * math.sin(7 * t), "gripper": 0.1}
    if k % 97 == 13:
        e["joint2"] = float("nan")
    if k % 89 == 7:
        e["joint4"] = float("inf")
    if k % 53 == 20:
        e["gripper"] = float("nan")  # not a tree joint: the residual stays
    return e


# The bad messages of the `bad` bag: (reason key on /diagnostics, builder) inserted after
# every 20th good message, cycling through the list.
def _bad_builders():
    names = ["joint1", "joint2", "joint4"]

    def nan(t, q, dq):
        m = joint_state(t, names, q, dq)
        m.position[1] = float("nan")
        return m

    def inf_velocity(t, q, dq):
        m = joint_state(t, names, q, dq)
        m.velocity[0] = float("inf")
        return m

    def short(t, q, dq):
        m = joint_state(t, names, q, dq)
        m.position = m.position[:2]
        return m

    def missing(t, q, dq):
        return joint_state(t, ["joint1", "joint2"], q, dq)

    def duplicate(t, q, dq):
        return joint_state(t, ["joint1", "joint2", "joint4", "joint2"], q, dq)

    return [("non_finite", nan), ("non_finite", inf_velocity), ("length_mismatch", short), ("missing_joint", missing), ("duplicate_joint", duplicate)]


BAD = _bad_builders()


def write(path, messages):
    path = pathlib.Path(path)
    if path.exists():
        for f in path.iterdir():
            f.unlink()
        path.rmdir()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        for t_rec, msg in messages:
            w.write(conn, int(round((T0 + t_rec) * 1e9)), TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def by_stamp(path, topic):
    """The messages on `topic` of the bag at `path`, keyed by their header stamp (sec, nanosec)."""
    out = {}
    with Reader(path) as r:
        for c, _, raw in r.messages():
            if c.topic == topic:
                m = TS.deserialize_cdr(raw, c.msgtype)
                out[(m.header.stamp.sec, m.header.stamp.nanosec)] = m
    return out


def main(out):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ts = [k / 1000 for k in range(2000)]
    shuffled = ["joint5", "joint1", "joint3", "joint4", "joint2"]
    write(out / "traj17_all", [(t, joint_state(t, shuffled, *traj17(t)[:2])) for t in ts])
    write(out / "traj17_actuated", [(t, joint_state(t, ["joint1", "joint2", "joint4"], *traj17(t)[:2])) for t in ts])
    smooth_names = ["joint4", "joint2", "joint1", "gripper"]
    smooth_at = lambda t: ({**smooth(t)[0], "gripper": 0.01}, {**smooth(t)[1], "gripper": 0.0})
    write(out / "smooth", [(t, joint_state(t, smooth_names, *smooth_at(t))) for t in ts])
    write(out / "efforts", [(t, joint_state(t, smooth_names, *smooth_at(t), effort=measured_effort(k, t))) for k, t in enumerate(ts)])
    bad = []
    names = ["joint1", "joint2", "joint4"]
    k_bad = 0
    for k in range(400):
        t = k / 200
        q, dq, _ = smooth(t)
        bad.append((t, joint_state(t, names, q, dq)))
        if k % 20 == 10:
            reason, build = BAD[k_bad % len(BAD)]
            bad.append((t + 1e-4, build(t + 1e-3, q, dq)))
            k_bad += 1
        if k % 50 == 25:
            # a repeated stamp
            bad.append((t + 2e-4, joint_state(t, names, q, dq)))
    write(out / "bad", bad)


def expected_rejects():
    """Reject counts the `bad` bag must produce, by reason."""
    counts = {}
    k_bad = 0
    for k in range(400):
        if k % 20 == 10:
            reason = BAD[k_bad % len(BAD)][0]
            counts[reason] = counts.get(reason, 0) + 1
            k_bad += 1
        if k % 50 == 25:
            counts["non_increasing_stamp"] = counts.get("non_increasing_stamp", 0) + 1
    return counts


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "bags")
