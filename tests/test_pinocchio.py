"""The open tree's dynamics against Pinocchio (the `pin` wheel) on real robots from
example-robot-data and on loopdyn's own URDFs: RNEA torques, the mass matrix D(q) (CRBA), the
joint-torque regressor and the RNEA derivatives ∂τ/∂q, ∂τ/∂q̇, all to 1e-9. Joints are matched by name (Pinocchio orders them its own
way) and regressor columns are reordered from Pinocchio's [m, mc, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pinocchio as pin
import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
LOOPDYN = os.environ.get("LOOPDYN_BIN", str(REPO / "target" / "release" / "loopdyn"))
ERD = pathlib.Path(pin.__file__).resolve().parents[4] / "share" / "example-robot-data" / "robots"

ROBOTS = {
    "ur5": ERD / "ur_description" / "urdf" / "ur5_robot.urdf",
    "panda": ERD / "panda_description" / "urdf" / "panda.urdf",
    "z1": ERD / "z1_description" / "urdf" / "z1.urdf",
    "talos": ERD / "talos_data" / "robots" / "talos_full_v2.urdf",
    "palletizer_tree": REPO / "urdf" / "palletizer.urdf",
    "five_link_tree": REPO / "urdf" / "five_link.urdf",
    "four_bar_tree": REPO / "urdf" / "four_bar.urdf",
    "mixed_joints": REPO / "tests" / "mixed_joints.urdf",
}

# loopdyn's per-link order [m, hx, hy, hz, ixx, ixy, ixz, iyy, iyz, izz] from Pinocchio's
# [m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz].
PIN_TO_LOOPDYN = [0, 1, 2, 3, 4, 5, 7, 6, 8, 9]


def terms(urdf, q, dq, ddq):
    fmt = lambda v: ",".join(repr(float(x)) for x in v)
    out = subprocess.run(
        [LOOPDYN, "terms", str(urdf), "--q", fmt(q), "--dq", fmt(dq), "--ddq", fmt(ddq)],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


def close(got, want, what):
    got, want = np.asarray(got), np.asarray(want)
    err = np.abs(got - want) - 1e-9 * np.maximum(1.0, np.abs(want))
    assert err.max() <= 0, f"{what}: worst |diff| {np.abs(got - want).max():.3e}"


def pin_configuration(model, theta):
    """Pinocchio's q for joint angles `theta` (velocity order): a continuous joint is (cos, sin)."""
    q = np.zeros(model.nq)
    for j in model.joints[1:]:
        if j.nq == 2:
            q[j.idx_q:j.idx_q + 2] = np.cos(theta[j.idx_v]), np.sin(theta[j.idx_v])
        else:
            q[j.idx_q] = theta[j.idx_v]
    return q


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_tree_dynamics_match_pinocchio(name):
    path = ROBOTS[name]
    assert path.exists(), path
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    names = [terms(path, *[np.zeros(model.nv)] * 3)["joints"]][0]
    assert sorted(names) == sorted(model.names[1:]), "same joints"
    pin_index = [model.getJointId(n) for n in names]  # loopdyn order -> pinocchio joint id
    rng = np.random.default_rng(7)
    perm = [model.joints[j].idx_v for j in pin_index]  # loopdyn order -> pinocchio velocity index
    for _ in range(3):
        theta, dq, ddq = rng.uniform(-np.pi, np.pi, model.nv), rng.uniform(-2, 2, model.nv), rng.uniform(-3, 3, model.nv)
        q = pin_configuration(model, theta)
        t = terms(path, theta[perm], dq[perm], ddq[perm])
        tau = pin.rnea(model, data, q, dq, ddq)
        close(t["tau"], tau[perm], f"{name}: tau")
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        close(t["D"], m[np.ix_(perm, perm)], f"{name}: D(q)")
        y = pin.computeJointTorqueRegressor(model, data, q, dq, ddq)
        cols = [10 * (j - 1) + PIN_TO_LOOPDYN[k] for j in pin_index for k in range(10)]
        close(t["regressor"], y[np.ix_(perm, cols)], f"{name}: regressor")
        dtau_dq, dtau_dv, _ = pin.computeRNEADerivatives(model, data, q, dq, ddq)
        close(t["dtau_dq"], dtau_dq[np.ix_(perm, perm)], f"{name}: dtau/dq")
        close(t["dtau_ddq"], dtau_dv[np.ix_(perm, perm)], f"{name}: dtau/ddq")
        # and our own identity, regressor · π = τ
        close(np.asarray(t["regressor"]) @ np.asarray(t["inertial_parameters"]), t["tau"], f"{name}: Y pi")
        close(np.asarray(t["C"]) + np.asarray(t["G"]) + np.asarray(t["D"]) @ ddq[perm], t["tau"], f"{name}: D qdd + C + G")


def test_regressor_parameters_are_pinocchios_inertias():
    path = ROBOTS["palletizer_tree"]
    model = pin.buildModelFromUrdf(str(path))
    t = terms(path, *[np.zeros(model.nv)] * 3)
    mine = np.asarray(t["inertial_parameters"]).reshape(-1, 10)
    for i, n in enumerate(t["joints"]):
        theirs = model.inertias[model.getJointId(n)].toDynamicParameters()[PIN_TO_LOOPDYN]
        close(mine[i], theirs, f"inertia of {n}")
