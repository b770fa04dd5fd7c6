"""`loopdyn inspect --base-parameters` against FIGAROH on tree robots: FIGAROH's own base
parameters (its double QR on Pinocchio's joint-torque regressor, random states) must span the
same linear functionals of the inertial parameters as loopdyn's — the same count, and every
expression of one a combination of the other's. loopdyn's standard parameters also hold the
joints' drive terms; the comparison is on the inertial ones (FIGAROH runs without)."""

import json
import re
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from figaroh.identification.parameter import get_standard_parameters
from figaroh.tools.qrdecomposition import QRDecomposer
from figaroh.tools.regressor import build_regressor_reduced, get_index_eliminate
from test_pinocchio import ERD, LOOPDYN, REPO, pin_configuration

ROBOTS = {
    "ur5": ERD / "ur_description" / "urdf" / "ur5_robot.urdf",
    "panda": ERD / "panda_description" / "urdf" / "panda.urdf",
    "two_link": REPO / "urdf" / "two_link.urdf",
}

# FIGAROH's names of a body's ten parameters (Pinocchio's regressor order) → loopdyn's kinds.
KINDS = {"m": "m", "mx": "mx", "my": "my", "mz": "mz", "Ixx": "Ixx", "Ixy": "Ixy",
         "Iyy": "Iyy", "Ixz": "Ixz", "Iyz": "Iyz", "Izz": "Izz"}
DRIVE = ("armature", "viscous", "coulomb", "offset")


def figaroh_base(urdf):
    """FIGAROH's map M (base = M θ) over loopdyn's names of the inertial parameters, and its
    base parameters' expressions."""
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    rng = np.random.default_rng(5)
    rows = []
    for _ in range(400):
        q = pin_configuration(model, rng.uniform(-np.pi, np.pi, model.nv))
        v, a = rng.uniform(-1, 1, model.nv), rng.uniform(-2, 2, model.nv)
        rows.append(pin.computeJointTorqueRegressor(model, data, q, v, a))
    W = np.vstack(rows)
    params_std = get_standard_parameters(model)
    idx_e, params_r = get_index_eliminate(W, params_std, 1e-6)
    W_e = build_regressor_reduced(W, idx_e)
    qr = QRDecomposer()
    _, _, expressions, _ = qr.double_decomposition(np.zeros(W_e.shape[0]), W_e, params_r)
    # FIGAROH names a body by its joint; loopdyn by the link the joint moves.
    child = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and model.frames[frame.parentFrame].type == pin.FrameType.JOINT:
            child[model.names[frame.parentJoint]] = frame.name
    names = []
    for p in qr.M_params_r:
        kind, joint = p.split("_", 1)
        names.append(f"{child[joint]}/{KINDS[kind]}")
    return np.asarray(qr.M), names, expressions


def loopdyn_base(urdf):
    out = subprocess.run([LOOPDYN, "inspect", str(urdf), "--base-parameters", "--json"],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["base_parameters"]


def rank(m, tol=1e-7):
    s = np.linalg.svd(m, compute_uv=False)
    return int((s > tol * max(s[0], 1.0)).sum()) if s.size else 0


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_base_parameters_span_what_figaroh_finds(robot, tmp_path):
    # Pinocchio's URDF reader makes a <mimic> joint an independent one, loopdyn a coupled one:
    # both get the file without (Panda's second finger).
    text = re.sub(r"<mimic[^>]*/>", "", ROBOTS[robot].read_text())
    urdf = tmp_path / ROBOTS[robot].name
    urdf.write_text(text)
    M, fig_names, fig_expressions = figaroh_base(urdf)
    ours = loopdyn_base(urdf)
    standard = [p["name"] for p in ours["standard"]]
    inertial = [n for n in standard if not n.endswith(DRIVE)]
    drive = [n for n in standard if n.endswith(DRIVE)]
    # loopdyn's base functionals B over its standard parameters.
    B = np.zeros((ours["count"], len(standard)))
    for k, p in enumerate(ours["parameters"]):
        for name, c in p["terms"].items():
            B[k, standard.index(name)] = c
    # Y_c = Y_b B, Y_b of full column rank: the inertial columns' row space is B's restricted
    # to them, what the base parameters would be without drive terms.
    ours_inertial = B[:, [standard.index(n) for n in inertial]]
    # FIGAROH's over the same names (a parameter it eliminated as moving nothing is a zero column).
    F = np.zeros((M.shape[0], len(inertial)))
    for j, name in enumerate(fig_names):
        F[:, inertial.index(name)] = M[:, j]
    r_ours, r_fig = rank(ours_inertial), rank(F)
    assert r_ours == r_fig == M.shape[0], (robot, r_ours, r_fig, fig_expressions)
    # Each joint's viscous and Coulomb friction and offset act on it alone, in a way no inertia
    # does: each is a base parameter of its own. The first joint's armature turns about an axis
    # fixed to the base, as the first link's inertia about it does: it regroups into it.
    kept = {p["name"] for p in ours["parameters"]}
    for name in drive:
        if not name.endswith("/armature"):
            assert name in kept, (robot, name)
    assert drive[0].endswith("/armature") and drive[0] not in kept, (robot, drive[0])
    assert r_ours + 3 * (len(drive) // 4) <= ours["count"] < r_ours + len(drive), (robot, ours["count"])
    assert rank(np.vstack([ours_inertial, F])) == r_fig, (robot, fig_expressions)
    # Both call the same parameters unidentifiable (zero columns), among the inertial ones.
    fig_zero = {n for n in inertial if n not in fig_names}
    ours_zero = {n for n in ours["unidentifiable"] if not n.endswith(DRIVE)}
    assert ours_zero == fig_zero, (robot, ours_zero ^ fig_zero)
