"""SDF read natively: Cassie (example-robot-data's cassie_v2.sdf, Agility Robotics), fixed at
its pelvis, knee springs locked, the ten motor joints actuated. loopdyn chooses the cuts (the
four ball joints) and solves the other joints along a motion of the actuated ones. Checked
without loopdyn's reading of the file, by a small SDF reader here and Pinocchio:
- every cut closes: the cut joint's frame, carried by the SDF poses from its parent link and
  from its child link, is one point at every solved configuration;
- power balance: τ_cᵀ q̇_a = d/dt (kinetic + potential energy) + the joints' damping losses, the
  energy from a Pinocchio model built here from the SDF's links, joints and inertials."""

import csv
import io
import json
import os
import pathlib
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from test_pinocchio import ERD

REPO = pathlib.Path(__file__).resolve().parent.parent
LOOPDYN = os.environ.get("LOOPDYN_BIN", str(REPO / "target" / "release" / "loopdyn"))
CASSIE = ERD / "cassie_description" / "robots" / "cassie_v2.sdf"
MOTORS = [f"{s}-{j}-op" for s in ("left", "right") for j in ("roll", "yaw", "pitch", "knee", "foot")]
LOCKED = ["left-knee-shin-joint", "right-knee-shin-joint"]
OPTIONS = ["--fixed-base", "--actuated", ",".join(MOTORS)] + [a for j in LOCKED for a in ("--lock", j)]
H = 1e-4
N = 600


def run(*args):
    return subprocess.run([LOOPDYN, *map(str, args)], check=True, capture_output=True, text=True).stdout


def se3(text):
    v = [float(x) for x in (text or "0 0 0 0 0 0").split()]
    return pin.SE3(pin.rpy.rpyToMatrix(*v[3:]), np.array(v[:3]))


def read_sdf(path):
    """Links (model-frame pose at q = 0, inertial in that frame) and joints (frame at q = 0,
    axis in it, damping) of an SDF 1.6 model whose poses are all in the model frame."""
    model = ET.parse(path).getroot().find("model")
    links = {}
    for l in model.findall("link"):
        pose = se3(l.findtext("pose"))
        i = l.find("inertial")
        I = i.find("inertia")
        g = {k: float(I.findtext(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        M = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
        c = se3(i.findtext("pose"))
        links[l.get("name")] = (pose, pin.Inertia(float(i.findtext("mass")), c.translation, c.rotation @ M @ c.rotation.T))
    joints = {}
    for j in model.findall("joint"):
        child = j.findtext("child").strip()
        frame = links[child][0] * se3(j.findtext("pose"))
        axis = j.find("axis")
        xyz = np.array([float(x) for x in axis.findtext("xyz").split()]) if axis is not None else np.zeros(3)
        damping = float(axis.findtext("dynamics/damping") or 0) if axis is not None else 0.0
        joints[j.get("name")] = dict(type=j.get("type"), parent=j.findtext("parent").strip(), child=child, frame=frame, axis=xyz / max(np.linalg.norm(xyz), 1e-300), damping=damping)
    return links, joints


def tree_order(links, joints, cuts, root):
    """Tree joints breadth first from `root`: (joint, from link, to link, reversed)."""
    reached, out, frontier = {root}, [], [root]
    while frontier:
        nxt = []
        for l in frontier:
            for name, j in joints.items():
                if name in cuts or (j["parent"] != l and j["child"] != l):
                    continue
                other = j["child"] if j["parent"] == l else j["parent"]
                if other in reached:
                    continue
                reached.add(other)
                out.append((name, l, other, j["parent"] != l))
                nxt.append(other)
        frontier = nxt
    assert reached == set(links), set(links) - reached
    return out


def placements(links, joints, order, q):
    """World pose of every link at joint positions q (locked and missing joints at 0)."""
    pose = {order[0][1]: links[order[0][1]][0]}
    for name, a, b, rev in order:
        j = joints[name]
        angle = q.get(name, 0.0) * (-1 if rev else 1)
        rot = pin.SE3(pin.exp3(j["axis"] * angle), np.zeros(3))
        pose[b] = pose[a] * links[a][0].inverse() * j["frame"] * rot * j["frame"].inverse() * links[b][0]
    return pose


def pinocchio_tree(links, joints, order, locked):
    """A Pinocchio model of the tree, built from the SDF: each moving joint at its frame, axis
    reversed where the tree meets it from its child; locked joints' links appended rigidly."""
    model = pin.Model()
    frame_of = {order[0][1]: (0, links[order[0][1]][0])}  # link -> (pin joint, pin joint's world frame at 0)
    idx = {}
    model.appendBodyToJoint(0, links[order[0][1]][1], pin.SE3.Identity())
    for name, a, b, rev in order:
        j = joints[name]
        parent, pframe = frame_of[a]
        placement = pframe.inverse() * j["frame"]
        if name in locked:
            frame_of[b] = (parent, pframe)
            body = pframe.inverse() * links[b][0]
            model.appendBodyToJoint(parent, links[b][1].se3Action(body), pin.SE3.Identity())
            continue
        axis = -j["axis"] if rev else j["axis"]
        jid = model.addJoint(parent, pin.JointModelRevoluteUnaligned(axis), placement, name)
        idx[name] = model.idx_qs[jid]
        frame_of[b] = (jid, j["frame"])
        model.appendBodyToJoint(jid, links[b][1].se3Action(j["frame"].inverse() * links[b][0]), pin.SE3.Identity())
    return model, idx


def test_cassie_closes_its_loops_and_balances_power(tmp_path):
    info = json.loads(run("inspect", "--json", CASSIE, *OPTIONS))
    assert info["format"] == "sdf"
    cuts = {l["name"] for l in info["loops"]}
    assert cuts == {f"{s}-{j}" for s in ("left", "right") for j in ("pitch-rod-joint", "plantar-foot-joint")}
    assert sorted(info["actuated"]) == sorted(MOTORS)

    t = np.arange(N) * H
    act = info["actuated"]
    path = tmp_path / "states.csv"
    rows = {}
    for k, a in enumerate(act):
        w, amp = 3.0 + 0.7 * k, 0.15
        q0 = info["reference"][a]
        rows[a] = (q0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t))
    with open(path, "w") as f:
        f.write(",".join(["t"] + [f"{c}:{a}" for a in act for c in ("q", "dq", "ddq")]) + "\n")
        for i in range(N):
            f.write(",".join([repr(float(t[i]))] + [repr(float(rows[a][c][i])) for a in act for c in range(3)]) + "\n")
    out = list(csv.DictReader(io.StringIO(run("solve", CASSIE, "--states", path, *OPTIONS))))
    q = {a: rows[a][0] for a in act}
    dq = {a: rows[a][1] for a in act}
    for j in info["passive"]:
        q[j] = np.array([float(r[f"q:{j}"]) for r in out])
        dq[j] = np.array([float(r[f"dq:{j}"]) for r in out])
    tau = {a: np.array([float(r[f"tau:{a}"]) for r in out]) for a in act}

    links, joints = read_sdf(CASSIE)
    order = tree_order(links, joints, cuts, "pelvis")
    worst = 0.0
    for i in range(0, N, 50):
        pose = placements(links, joints, order, {j: v[i] for j, v in q.items()})
        for c in cuts:
            j = joints[c]
            via_parent = pose[j["parent"]] * links[j["parent"]][0].inverse() * j["frame"]
            via_child = pose[j["child"]] * links[j["child"]][0].inverse() * j["frame"]
            worst = max(worst, np.linalg.norm(via_parent.translation - via_child.translation))
    assert worst < 1e-9, worst

    model, idx = pinocchio_tree(links, joints, order, LOCKED)
    data = model.createData()
    energy = np.zeros(N)
    for i in range(N):
        qv, vv = np.zeros(model.nq), np.zeros(model.nv)
        for name, k in idx.items():
            qv[k], vv[k] = q[name][i], dq[name][i]
        energy[i] = pin.computeKineticEnergy(model, data, qv, vv) + pin.computePotentialEnergy(model, data, qv)
    # Central differences of the energy, against the power in and the damping losses.
    power_in = sum(tau[a] * dq[a] for a in act)
    losses = sum(joints[j]["damping"] * dq[j] ** 2 for j in idx)
    dE = (energy[2:] - energy[:-2]) / (2 * H)
    residual = np.abs(power_in[1:-1] - losses[1:-1] - dE)
    scale = np.abs(power_in).max()
    assert scale > 1.0, scale
    assert residual.max() < 1e-5 * scale, (residual.max(), scale)


def test_the_node_reads_cassie_with_its_reading_parameters(start_node, replay, tmp_path):
    """The node's fixed_base, actuated_joints and locked_joints do for an SDF what the command
    line's --fixed-base, --actuated and --lock do: the node loads Cassie from urdf_path, and its
    ~/torques on a bag equal `loopdyn bag`'s with the same parameters from a file, whose
    robot is the one the test above checks."""
    import make_bags
    from conftest import ZERO_LOSS

    info = json.loads(run("inspect", "--json", CASSIE, *OPTIONS))
    msgs = []
    for k in range(300):
        t = k * 1e-3
        q = {a: info["reference"][a] + 0.1 * np.sin((2.0 + i) * t) for i, a in enumerate(MOTORS)}
        dq = {a: 0.1 * (2.0 + i) * np.cos((2.0 + i) * t) for i, a in enumerate(MOTORS)}
        msgs.append((t, make_bags.joint_state(t, MOTORS, q, dq)))
    bag = tmp_path / "cassie_bag"
    make_bags.write(bag, msgs)
    params = ["-p", f"urdf_path:={CASSIE}", "-p", "fixed_base:=true",
              "-p", f"actuated_joints:=[{','.join(MOTORS)}]", "-p", f"locked_joints:=[{','.join(LOCKED)}]"]
    node = start_node(*params, *ZERO_LOSS)
    _, rec = replay(bag)
    live = rec["/loopdyn/torques"]
    assert len(live) >= 298, (len(live), node.output())
    out = tmp_path / "offline"
    pfile = tmp_path / "p.yaml"
    pfile.write_text(f"/**:\n  ros__parameters:\n    urdf_path: {CASSIE}\n    fixed_base: true\n"
                     f"    actuated_joints: [{', '.join(MOTORS)}]\n    locked_joints: [{', '.join(LOCKED)}]\n")
    run("bag", bag, out, "--params-file", pfile)
    offline = make_bags.by_stamp(out, "/loopdyn/torques")
    for _, m in live:
        o = offline[(m.header.stamp.sec, m.header.stamp.nanosec)]
        assert sorted(m.name) == sorted(MOTORS)
        assert np.all(np.isfinite(m.effort))
        # The two runs agree to the closure's rounding (loop condition ~750 here; measured 4e-12
        # relative), not bit for bit as the MJCF slider-crank's do.
        np.testing.assert_allclose(np.asarray(m.effort), np.asarray(o.effort), rtol=1e-9, atol=1e-9)
