"""`loopdyn identify` from a rosbag2 bag gives the numbers it gives from the same samples as a
CSV, and a bag without efforts is refused naming what is missing. The samples: positions of a
multi-sine motion of the five-link robot and the torques `loopdyn solve` gives for a heavier
robot, with Gaussian noise; the bag is written by rosbags (MCAP), stamps from 100 s."""

import csv
import io
import json
import math
import os
import pathlib
import re
import subprocess

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

REPO = pathlib.Path(__file__).resolve().parent.parent
LOOPDYN = os.environ.get("LOOPDYN_BIN", str(REPO / "target" / "release" / "loopdyn"))
TS = get_typestore(Stores.ROS2_JAZZY)
JointState = TS.types["sensor_msgs/msg/JointState"]
Header = TS.types["std_msgs/msg/Header"]
Time = TS.types["builtin_interfaces/msg/Time"]
ACT = ["joint1", "joint2", "joint4"]
RATE, T0 = 500, 100


def motion(t):
    ref = [0.0, math.pi / 2, 0.0]
    q, v, a = [], [], []
    for j in range(3):
        qj = vj = aj = 0.0
        for k in range(1, 5):
            w = 2 * math.pi * 0.1 * k
            amp, phi = 0.3 / k, 1.3 * j + 0.7 * k
            qj += amp * math.sin(w * t + phi)
            vj += amp * w * math.cos(w * t + phi)
            aj -= amp * w * w * math.sin(w * t + phi)
        q.append(ref[j] + qj), v.append(vj), a.append(aj)
    return q, v, a


def heavier(text):
    """Every link 20 % heavier, and a viscous friction on every joint."""
    text = re.sub(r'<mass value="([0-9.]+)"/>', lambda m: f'<mass value="{1.2 * float(m.group(1))}"/>', text)
    return text.replace("</joint>", '<dynamics damping="0.25" friction="0"/></joint>')


def identified_alike(tmp_path, urdf, data, bag):
    """`identify` of the same samples as a CSV and as a bag: the same sample counts, base
    parameters and estimates (1e-9); the CSV's report."""
    reports = []
    for source in (data, bag):
        report = tmp_path / f"{source.stem}.json"
        subprocess.run([LOOPDYN, "identify", str(urdf), "--data", str(source),
                        "-o", str(tmp_path / f"{source.stem}.urdf"), "--report", str(report)],
                       check=True, capture_output=True, text=True)
        reports.append(json.loads(report.read_text()))
    a, b = reports
    assert a["samples"] == b["samples"]
    for x, y in zip(a["base_parameters"], b["base_parameters"]):
        assert x["expression"] == y["expression"]
        assert abs(x["estimate"] - y["estimate"]) <= 1e-9 * max(1.0, abs(x["estimate"])), (x, y)
    return a


def test_a_bag_gives_what_its_csv_gives(tmp_path):
    truth = tmp_path / "truth.urdf"
    truth.write_text(heavier((REPO / "urdf" / "five_link.urdf").read_text()))
    n = 20 * RATE
    states = tmp_path / "states.csv"
    with open(states, "w") as f:
        f.write(",".join(["t"] + [f"{c}:{j}" for c in ("q", "dq", "ddq") for j in ACT]) + "\n")
        for k in range(n):
            t = k / RATE
            q, v, a = motion(t)
            f.write(",".join(repr(x) for x in [t] + q + v + a) + "\n")
    out = subprocess.run([LOOPDYN, "solve", str(truth), "--states", str(states)],
                         check=True, capture_output=True, text=True).stdout
    rows = list(csv.DictReader(io.StringIO(out)))
    rng = np.random.default_rng(3)
    data = tmp_path / "data.csv"
    bag = tmp_path / "data_bag"
    no_effort = tmp_path / "no_effort_bag"
    with open(data, "w") as f, Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w, \
            Writer(no_effort, version=9, storage_plugin=StoragePlugin.MCAP) as w2:
        conn = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        conn2 = w2.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        f.write(",".join(["t"] + [f"q:{j}" for j in ACT] + [f"tau:{j}" for j in ACT]) + "\n")
        for k, row in enumerate(rows):
            t = k / RATE
            q = motion(t)[0]
            tau = [float(row[f"tau:{j}"]) + 0.05 * rng.standard_normal() for j in ACT]
            # The bag's time is its stamps': the CSV gets the same numbers.
            ns = T0 * 1_000_000_000 + k * (1_000_000_000 // RATE)
            stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            tb = stamp.sec + 1e-9 * stamp.nanosec
            f.write(",".join(repr(x) for x in [tb] + q + tau) + "\n")
            msg = JointState(header=Header(stamp=stamp, frame_id=""), name=ACT,
                             position=np.array(q), velocity=np.array([], dtype=np.float64),
                             effort=np.array(tau))
            w.write(conn, ns, TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
            msg.effort = np.array([], dtype=np.float64)
            w2.write(conn2, ns, TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    a = identified_alike(tmp_path, REPO / "urdf" / "five_link.urdf", data, bag)
    # The heavier robot was found: the identified model's residual is the noise's, filtered
    # (below 0.05), where the description's is the missing mass and friction.
    assert a["samples"]["used"] > 100
    for j in ACT:
        identified, nominal = a["data"][0]["rms_identified"][j], a["data"][0]["rms_nominal"][j]
        assert identified < 0.05 < nominal, (j, identified, nominal)
    done = subprocess.run([LOOPDYN, "identify", str(REPO / "urdf" / "five_link.urdf"), "--data", str(no_effort),
                           "-o", str(tmp_path / "x.urdf")], capture_output=True, text=True)
    assert done.returncode == 1
    assert "no_effort_bag: message 0 on /joint_states: no effort of 'joint1'" in done.stderr, done.stderr


def test_excite_bag_replayed_with_efforts_identifies_as_its_csv(tmp_path):
    """`excite --bag` → a replay of its JointStates that records the efforts of a heavier
    robot (from `loopdyn solve` on that robot) → `identify` on the bag and on the same samples
    as CSV: the same numbers, and the heavier robot found."""
    from rosbags.rosbag2 import Reader

    urdf = REPO / "urdf" / "five_link.urdf"
    truth = tmp_path / "truth.urdf"
    truth.write_text(heavier(urdf.read_text()))
    traj, traj_bag = tmp_path / "traj.csv", tmp_path / "traj_bag"
    done = subprocess.run([LOOPDYN, "excite", str(urdf), "--duration", "20", "--harmonics", "4",
                           "--rate", str(RATE), "--iterations", "300", "-o", str(traj), "--bag", str(traj_bag)],
                          check=True, capture_output=True, text=True)
    assert "condition number" in done.stderr
    rows = list(csv.DictReader(open(traj)))
    assert len(rows) == 20 * RATE + 1
    out = subprocess.run([LOOPDYN, "solve", str(truth), "--states", str(traj)],
                         check=True, capture_output=True, text=True).stdout
    tau = {float(r["t"]): [float(r[f"tau:{j}"]) for j in ACT] for r in csv.DictReader(io.StringIO(out))}
    rng = np.random.default_rng(5)
    data, bag = tmp_path / "data.csv", tmp_path / "data_bag"
    seen = 0
    with Reader(traj_bag) as r, open(data, "w") as f, \
            Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        f.write(",".join(["t"] + [f"{k}:{j}" for k in ("q", "dq", "tau") for j in ACT]) + "\n")
        for c, ns, raw in r.messages():
            assert c.topic == "/joint_states"
            msg = TS.deserialize_cdr(raw, c.msgtype)
            assert list(msg.name) == ACT and len(msg.effort) == 0
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            row = rows[seen]
            # The bag holds the CSV's samples: stamps to the nanosecond, the same numbers.
            assert abs(t - float(row["t"])) < 1e-9
            assert all(msg.position[k] == float(row[f"q:{j}"]) for k, j in enumerate(ACT))
            assert all(msg.velocity[k] == float(row[f"dq:{j}"]) for k, j in enumerate(ACT))
            effort = [x + 0.05 * rng.standard_normal() for x in tau[float(row["t"])]]
            msg.effort = np.array(effort)
            w.write(conn, ns, TS.serialize_cdr(msg, c.msgtype))
            values = [t] + list(msg.position) + list(msg.velocity) + effort
            f.write(",".join(repr(float(x)) for x in values) + "\n")
            seen += 1
    assert seen == len(rows)
    a = identified_alike(tmp_path, urdf, data, bag)
    for j in ACT:
        identified, nominal = a["data"][0]["rms_identified"][j], a["data"][0]["rms_nominal"][j]
        assert identified < 0.05 < nominal, (j, identified, nominal)
