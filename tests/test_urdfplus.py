"""URDF+ robots (tests/urdfplus/, GRBDA's models) read natively, checked without loopdyn's
dynamics: along a trajectory of the independent joints, `loopdyn solve` gives the passive and
coupled joints and τ_c; then, with Pinocchio on the same file read as a plain URDF tree and a
reader of the URDF+ elements written here,
- every loop is closed: the predecessor's and successor's constraint frames coincide in
  position (and, for a revolute loop, in the direction of its axis);
- every coupling holds: ratio · Σ q (nearest common ancestor → predecessor) = Σ q (→ successor);
- the solved velocities are the time derivatives of the solved positions (W, by finite
  differences);
- power balance: τ_cᵀ q̇_a = d/dt (kinetic + potential energy) of the tree (no friction, so the
  constraint forces do no work): τ_c is right whatever the closure's internals."""

import csv
import io
import json
import os
import pathlib
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
LOOPDYN = os.environ.get("LOOPDYN_BIN", str(REPO / "target" / "release" / "loopdyn"))
ROBOTS = sorted((REPO / "tests" / "urdfplus").glob("*.urdf"))
H = 1e-4  # time step of the trajectory (s)


def inspect(urdf):
    out = subprocess.run([LOOPDYN, "inspect", "--json", str(urdf)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout), out.stderr


def pose(el):
    """(R, p) of an <origin> element (identity if absent)."""
    o = el.find("origin") if el is not None else None
    xyz = [float(x) for x in o.get("xyz", "0 0 0").split()] if o is not None else [0.0] * 3
    rpy = [float(x) for x in o.get("rpy", "0 0 0").split()] if o is not None else [0.0] * 3
    return pin.rpy.rpyToMatrix(*rpy), np.array(xyz)


def pin_q(model, theta):
    q = np.zeros(model.nq)
    for j in model.joints[1:]:
        if j.nq == 2:
            q[j.idx_q:j.idx_q + 2] = np.cos(theta[j.idx_v]), np.sin(theta[j.idx_v])
        else:
            q[j.idx_q] = theta[j.idx_v]
    return q


@pytest.mark.parametrize("urdf", ROBOTS, ids=[p.stem for p in ROBOTS])
def test_urdfplus_robot(urdf, tmp_path):
    info, stderr = inspect(urdf)
    assert info["format"] == "urdf+"
    root = ET.parse(urdf).getroot()
    loops, couplings = root.findall("loop"), root.findall("coupling")
    independent = [j.get("name") for j in root.findall("joint")
                   if j.get("type") != "fixed" and j.get("independent", "true") in ("true", "True")]
    # The actuated joints are the independent ones, less those a coupling fixes by default.
    assert set(info["actuated"]) <= set(independent), info["actuated"]
    assert len(info["passive"]) + len(info["couplings"]) + len(info["actuated"]) == len(info["tree_joints"])

    # A trajectory of the actuated joints about the assembled reference.
    act = info["actuated"]
    t = np.arange(0.0, 0.3 + H / 2, H)
    w = np.array([2.0 + 1.3 * k for k in range(len(act))])
    ph = np.array([0.4 * k for k in range(len(act))])
    amp = 0.15
    qa = np.array([info["reference"][a] for a in act]) + amp * np.sin(np.outer(t, w) + ph)
    dqa = amp * w * np.cos(np.outer(t, w) + ph)
    ddqa = -amp * w * w * np.sin(np.outer(t, w) + ph)
    states = tmp_path / "states.csv"
    with open(states, "w") as f:
        f.write(",".join(["t"] + [f"{c}:{a}" for a in act for c in ("q", "dq", "ddq")]) + "\n")
        for i, ti in enumerate(t):
            row = [repr(float(ti))] + [repr(float(v[i, k])) for k in range(len(act)) for v in (qa, dqa, ddqa)]
            f.write(",".join(row) + "\n")
    out = subprocess.run([LOOPDYN, "solve", str(urdf), "--states", str(states)], check=True, capture_output=True, text=True)
    rows = list(csv.DictReader(io.StringIO(out.stdout)))
    assert len(rows) == len(t)
    names = info["tree_joints"]
    q = np.array([[float(r.get(f"q:{j}", "nan")) for j in names] for r in rows])
    dq = np.array([[float(r.get(f"dq:{j}", "nan")) for j in names] for r in rows])
    for k, a in enumerate(act):
        q[:, names.index(a)], dq[:, names.index(a)] = qa[:, k], dqa[:, k]
    assert np.isfinite(q).all() and np.isfinite(dq).all()
    tau = np.array([[float(r[f"tau:{a}"]) for a in act] for r in rows])

    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    order = [names.index(model.names[i]) for i in range(1, model.njoints)]
    theta, vel = q[:, order], dq[:, order]

    # Velocities are the derivatives of the positions.
    fd = (theta[2:] - theta[:-2]) / (2 * H)
    scale = max(1.0, np.abs(vel).max())
    assert np.abs(fd - vel[1:-1]).max() <= 1e-5 * scale, np.abs(fd - vel[1:-1]).max()

    # Couplings, from the file: ratio · Σ q (NCA → predecessor) = Σ q (NCA → successor).
    parent = {j.find("child").get("link"): j for j in root.findall("joint")}

    def chain(link):
        out = []
        while link in parent:
            out.append(parent[link])
            link = parent[link].find("parent").get("link")
        return out

    def path(link, nca):
        js = []
        while link != nca:
            j = parent[link]
            if j.get("type") != "fixed":
                js.append(j.get("name"))
            link = j.find("parent").get("link")
        return js

    for c in couplings:
        pred, succ = c.find("predecessor").get("link"), c.find("successor").get("link")
        up = [pred] + [j.find("parent").get("link") for j in chain(pred)]
        nca = next(l for l in [succ] + [j.find("parent").get("link") for j in chain(succ)] if l in up)
        ratio = float(c.find("ratio").get("value"))
        lhs = ratio * sum(q[:, names.index(j)] for j in path(pred, nca))
        rhs = sum(q[:, names.index(j)] for j in path(succ, nca))
        assert np.abs(lhs - rhs).max() <= 1e-9 * max(1.0, np.abs(lhs).max()), c.get("name")

    energy = []
    for i in range(len(t)):
        qp = pin_q(model, theta[i])
        pin.forwardKinematics(model, data, qp, vel[i])
        pin.updateFramePlacements(model, data)
        # Loops: the two constraint frames meet.
        for lp in loops:
            ends = []
            for tag in ("predecessor", "successor"):
                e = lp.find(tag)
                body = data.oMf[model.getFrameId(e.get("link"))]
                r, p = pose(e)
                ends.append((body.rotation @ r, body.translation + body.rotation @ p))
            gap = np.linalg.norm(ends[0][1] - ends[1][1])
            assert gap <= 1e-9, f"{lp.get('name')} open by {gap:.2e} m at t = {t[i]}"
            if lp.get("type") in ("revolute", "continuous"):
                axis = np.array([float(x) for x in lp.find("axis").get("xyz").split()]) if lp.find("axis") is not None else np.array([1.0, 0, 0])
                # Closed, the successor's frame is the predecessor's turned about the axis.
                a0, a1 = ends[0][0] @ axis, ends[1][0] @ axis
                assert np.linalg.norm(np.cross(a0, a1)) <= 1e-9, f"{lp.get('name')}: axes apart"

        energy.append(pin.computeKineticEnergy(model, data, qp, vel[i]) + pin.computePotentialEnergy(model, data, qp))
    energy = np.array(energy)
    de = (energy[2:] - energy[:-2]) / (2 * H)
    power = (tau * dqa).sum(axis=1)[1:-1]
    # Central differences are second order: h² E''' / 6 of a trajectory this smooth.
    tol = 1e-5 * np.abs(power).max() + 1e-12
    assert np.abs(de - power).max() <= tol, f"power {np.abs(power).max():.3e}, worst imbalance {np.abs(de - power).max():.3e}"
