"""URDF+ robots (tests/urdfplus/, GRBDA's models) read natively, checked without loopdyn's
dynamics: along a trajectory of the independent joints, `loopdyn solve` gives the passive and
coupled joints and τ_c; then, with Pinocchio on the same file read as a plain URDF tree and a
reader of the URDF+ elements written here,
- the independent joints are the actuated ones, and the warnings name what they should;
- every loop is closed: the predecessor's and successor's constraint frames coincide;
- every coupling holds: ratio · Σ q (nearest common ancestor → predecessor) = Σ q (→ successor);
- the solved velocities are the time derivatives of the solved positions (W, by finite
  differences);
- τ_c = Wᵀ τ_tree with τ_tree from Pinocchio's RNEA and W by central differences of the closure;
- power balance: τ_cᵀ q̇_a = d/dt (kinetic + potential energy) of the tree (no friction, so the
  constraint forces do no work)."""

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

from test_pinocchio import pin_configuration

REPO = pathlib.Path(__file__).resolve().parent.parent
LOOPDYN = os.environ.get("LOOPDYN_BIN", str(REPO / "target" / "release" / "loopdyn"))
ROBOTS = sorted((REPO / "tests" / "urdfplus").glob("*.urdf"))
assert len(ROBOTS) == 7, ROBOTS
H = 1e-4  # time step of the trajectory (s)


def inspect(urdf):
    out = subprocess.run([LOOPDYN, "inspect", "--json", str(urdf)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def solve(urdf, path, act, rows):
    """loopdyn solve on rows of (q_a, q̇_a, q̈_a); the output rows as dicts."""
    with open(path, "w") as f:
        f.write(",".join(["t"] + [f"{c}:{a}" for a in act for c in ("q", "dq", "ddq")]) + "\n")
        for i, (q, v, a) in enumerate(rows):
            f.write(",".join([repr(float(i) * H)] + [repr(float(x[k])) for k in range(len(act)) for x in (q, v, a)]) + "\n")
    out = subprocess.run([LOOPDYN, "solve", str(urdf), "--states", str(path)], check=True, capture_output=True, text=True)
    return list(csv.DictReader(io.StringIO(out.stdout)))


def triangle_broken(link):
    i = link.find("inertial")
    if i is None:
        return False
    g = {k: float(i.find("inertia").get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    m = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
    e = np.sort(np.linalg.eigvalsh(m))
    return e[0] + e[1] < e[2] - 1e-9 * max(abs(e).max(), 1e-12)


def pose(el):
    """(R, p) of an <origin> element (identity if absent)."""
    o = el.find("origin") if el is not None else None
    xyz = [float(x) for x in o.get("xyz", "0 0 0").split()] if o is not None else [0.0] * 3
    rpy = [float(x) for x in o.get("rpy", "0 0 0").split()] if o is not None else [0.0] * 3
    return pin.rpy.rpyToMatrix(*rpy), np.array(xyz)


@pytest.mark.parametrize("urdf", ROBOTS, ids=[p.stem for p in ROBOTS])
def test_urdfplus_robot(urdf, tmp_path):
    info = inspect(urdf)
    assert info["format"] == "urdf+"
    root = ET.parse(urdf).getroot()
    loops, couplings = root.findall("loop"), root.findall("coupling")
    joints = {j.get("name"): j for j in root.findall("joint")}
    parent = {j.find("child").get("link"): j for j in root.findall("joint")}
    free = lambda j: joints[j].get("independent", "true") in ("true", "True")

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

    def paths(c):
        pred, succ = c.find("predecessor").get("link"), c.find("successor").get("link")
        up = [pred] + [j.find("parent").get("link") for j in chain(pred)]
        nca = next(l for l in [succ] + [j.find("parent").get("link") for j in chain(succ)] if l in up)
        return path(pred, nca), path(succ, nca)

    # The actuated joints: the independent ones, less the successor's joint of a coupling that
    # marks none of its joints dependent (and says so in a warning).
    implied = []
    for c in couplings:
        p, s = paths(c)
        if all(free(j) for j in p + s):
            implied.append(s[0])
    independent = [j for j in joints if joints[j].get("type") != "fixed" and free(j) and j not in implied]
    assert info["actuated"] == independent, (info["actuated"], independent)
    warned = " ".join(info["warnings"])
    for j in implied:
        assert f"joint '{j}' (the successor's) is taken" in warned, warned
    for link in root.findall("link"):
        assert (f"link '{link.get('name')}': the principal moments" in warned) == triangle_broken(link), link.get("name")

    # A trajectory of the actuated joints about the assembled reference.
    act = info["actuated"]
    t = np.arange(0.0, 0.3 + H / 2, H)
    w = np.array([2.0 + 1.3 * k for k in range(len(act))])
    ph = np.array([0.4 * k for k in range(len(act))])
    amp = 0.15
    qa = np.array([info["reference"][a] for a in act]) + amp * np.sin(np.outer(t, w) + ph)
    dqa = amp * w * np.cos(np.outer(t, w) + ph)
    ddqa = -amp * w * w * np.sin(np.outer(t, w) + ph)
    rows = solve(urdf, tmp_path / "states.csv", act, zip(qa, dqa, ddqa))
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
    assert all(j.nv == 1 for j in model.joints[1:])
    order = [names.index(model.names[i]) for i in range(1, model.njoints)]
    theta, vel = q[:, order], dq[:, order]

    # Velocities are the derivatives of the positions.
    fd = (theta[2:] - theta[:-2]) / (2 * H)
    scale = max(1.0, np.abs(vel).max())
    assert np.abs(fd - vel[1:-1]).max() <= 1e-5 * scale, np.abs(fd - vel[1:-1]).max()

    # Couplings, from the file: ratio · Σ q (NCA → predecessor) = Σ q (NCA → successor).
    for c in couplings:
        p, s = paths(c)
        ratio = float(c.find("ratio").get("value")) if c.find("ratio") is not None else 1.0
        lhs = ratio * sum(q[:, names.index(j)] for j in p)
        rhs = sum(q[:, names.index(j)] for j in s)
        assert np.abs(lhs - rhs).max() <= 1e-9 * max(1.0, np.abs(lhs).max()), c.get("name")

    # τ_c = Wᵀ τ_tree at three instants: τ_tree from Pinocchio's RNEA (q̈ by differences of the
    # solved q̇), W = ∂q/∂q_a by central differences of the closure (`solve` at q_a ± ε).
    eps = 1e-6
    for i in (len(t) // 4, len(t) // 2, 3 * len(t) // 4):
        probes = []
        for k in range(len(act)):
            for sign in (1, -1):
                x = qa[i].copy()
                x[k] += sign * eps
                probes.append((x, np.zeros(len(act)), np.zeros(len(act))))
        pr = solve(urdf, tmp_path / f"probe{i}.csv", act, probes)
        W = np.zeros((len(names), len(act)))
        for k in range(len(act)):
            hi, lo = pr[2 * k], pr[2 * k + 1]
            for r, j in enumerate(names):
                W[r, k] = (float(hi[f"q:{j}"]) - float(lo[f"q:{j}"])) / (2 * eps) if j not in act else float(j == act[k])
        ddq = (dq[i + 1] - dq[i - 1]) / (2 * H)
        tree = pin.rnea(model, data, pin_configuration(model, theta[i]), vel[i], ddq[order])
        tau_tree = np.zeros(len(names))
        tau_tree[order] = tree
        want = W.T @ tau_tree
        scale = max(1e-3, np.abs(want).max())
        assert np.abs(tau[i] - want).max() <= 1e-5 * scale, (tau[i], want)

    energy = []
    for i in range(len(t)):
        qp = pin_configuration(model, theta[i])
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
        energy.append(pin.computeKineticEnergy(model, data, qp, vel[i]) + pin.computePotentialEnergy(model, data, qp))
    energy = np.array(energy)
    de = (energy[2:] - energy[:-2]) / (2 * H)
    power = (tau * dqa).sum(axis=1)[1:-1]
    # Central differences are second order: h² E''' / 6 of a trajectory this smooth.
    tol = 1e-5 * np.abs(power).max() + 1e-12
    assert np.abs(de - power).max() <= tol, f"power {np.abs(power).max():.3e}, worst imbalance {np.abs(de - power).max():.3e}"
