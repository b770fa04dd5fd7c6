"""MJCF robots read natively, checked against MuJoCo on the same file: the hand-written ones
of tests/mjcf/, and the bundled URDF robots written as MJCF by `loopdyn convert`.

Along a trajectory of the actuated joints, `loopdyn solve` gives the other joints and τ_c. With
MuJoCo's own compiled model of the file, at the same states:
- the joints and actuated joints are MuJoCo's (names, actuator transmissions);
- every equality constraint holds: MuJoCo's constraint residual and J q̇ are zero at loopdyn's
  closed configuration (its anchors, relposes and couplings, not loopdyn's reading of them);
- the tree torques are MuJoCo's M q̈ + bias − passive forces (inertias from geoms, armature,
  damping);
- MuJoCo's constrained forward dynamics under τ_c (its M, bias, passive forces and constraint
  Jacobian; J̇q̇ by central differences of that Jacobian) give back the motion loopdyn solved;
- MuJoCo's own simulation (its soft-constraint solver), driven by τ_c alone, follows the
  trajectory, and drifts away from it without τ_c."""

import csv
import io
import json
import os
import pathlib
import subprocess

import mujoco
import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
LOOPDYN = os.environ.get("LOOPDYN_BIN", str(REPO / "target" / "release" / "loopdyn"))
ROBOTS = sorted((REPO / "tests" / "mjcf").glob("*.xml")) + [
    REPO / "urdf" / f"{name}.urdf" for name in ("four_bar", "five_link", "palletizer", "two_link")
]
H = 2e-4  # time step of the trajectory (s)
N = 1500  # samples: 0.3 s


def run(*args):
    return subprocess.run([LOOPDYN, *map(str, args)], check=True, capture_output=True, text=True).stdout


def joint_name(m, j):
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"


def trajectory(info, tmp_path, robot):
    """States of every joint along a smooth motion of the actuated joints from the reference:
    (t, q, q̇, q̈, τ_c, tree τ), each q a dict joint → array over samples."""
    act = info["actuated"]
    t = np.arange(N) * H
    rows = []
    for k, a in enumerate(act):
        w = 2 * np.pi * (1.3 + 0.4 * k)
        amp = 0.25
        q0 = info["reference"][a]
        rows.append((q0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)))
    path = tmp_path / "states.csv"
    with open(path, "w") as f:
        f.write(",".join(["t"] + [f"{c}:{a}" for a in act for c in ("q", "dq", "ddq")]) + "\n")
        for i in range(N):
            f.write(",".join([repr(float(t[i]))] + [repr(float(rows[k][c][i])) for k in range(len(act)) for c in range(3)]) + "\n")
    out = list(csv.DictReader(io.StringIO(run("solve", robot, "--states", path))))
    col = lambda name: np.array([float(r[name]) for r in out])
    q, dq, ddq = {}, {}, {}
    for k, a in enumerate(act):
        q[a], dq[a], ddq[a] = rows[k]
    for j in info["tree_joints"]:
        if j not in act:
            q[j], dq[j] = col(f"q:{j}"), col(f"dq:{j}")
            # Fourth-order central differences (the ends are never checked).
            v = dq[j]
            ddq[j] = np.full(N, np.nan)
            ddq[j][2:-2] = (v[:-4] - 8 * v[1:-3] + 8 * v[3:-1] - v[4:]) / (12 * H)
    tau = {a: col(f"tau:{a}") for a in act}
    tree = {j: col(f"tree_tau:{j}") for j in info["tree_joints"]}
    return t, q, dq, ddq, tau, tree


def equality_rows(m, d):
    return np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)


def jacobian(m, d, qpos):
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    rows = equality_rows(m, d)
    return d.efc_J[: d.nefc * m.nv].reshape(d.nefc, m.nv)[rows].copy()


@pytest.mark.parametrize("robot", ROBOTS, ids=[p.name for p in ROBOTS])
def test_mjcf_robot_matches_mujoco(robot, tmp_path):
    if robot.suffix == ".urdf":
        written = tmp_path / f"{robot.stem}.xml"
        run("convert", robot, written)
        robot = written
    info = json.loads(run("inspect", "--json", robot))
    assert info["format"] == "mjcf"
    m = mujoco.MjModel.from_xml_path(str(robot))
    m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_ACTUATION
    d = mujoco.MjData(m)

    names = [joint_name(m, j) for j in range(m.njnt)]
    assert sorted(names) == sorted(info["tree_joints"])
    driven = sorted({joint_name(m, m.actuator_trnid[a, 0]) for a in range(m.nu)})
    assert sorted(info["actuated"]) == driven
    qadr = {n: m.jnt_qposadr[j] for j, n in enumerate(names)}
    vadr = {n: m.jnt_dofadr[j] for j, n in enumerate(names)}

    t, q, dq, ddq, tau, tree = trajectory(info, tmp_path, robot)
    worst = {"closure": 0.0, "velocity": 0.0, "tree": 0.0, "forward": 0.0}
    scale_tree = max(np.abs(v).max() for v in tree.values())
    for i in range(5, N - 5, 97):
        qpos = np.zeros(m.nq)
        qvel = np.zeros(m.nv)
        qacc = np.zeros(m.nv)
        for n in names:
            qpos[qadr[n]], qvel[vadr[n]], qacc[vadr[n]] = q[n][i], dq[n][i], ddq[n][i]
        d.qvel[:] = qvel
        J = jacobian(m, d, qpos)
        rows = equality_rows(m, d)
        assert len(rows) == 0 if robot.stem == "two_link" else len(rows) > 0
        worst["closure"] = max(worst["closure"], np.abs(d.efc_pos[rows]).max(initial=0))
        worst["velocity"] = max(worst["velocity"], np.abs(J @ qvel).max(initial=0))
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        bias, passive = d.qfrc_bias.copy(), d.qfrc_passive.copy()
        # Tree inverse dynamics: MuJoCo's equation of motion without the constraint forces.
        tree_mj = M @ qacc + bias - passive
        worst["tree"] = max(worst["tree"], max(abs(tree_mj[vadr[n]] - tree[n][i]) for n in names))
        # Constrained forward dynamics under τ_c: M q̈ + bias − passive = S τ_c + Jᵀλ,
        # J q̈ = −J̇ q̇ (J's independent rows; planar loops repeat some).
        h = 1e-6
        Jdot = (jacobian(m, d, qpos + h * qvel) - jacobian(m, d, qpos - h * qvel)) / (2 * h)
        U, S, Vt = np.linalg.svd(J)
        r = int((S > 1e-9 * S.max(initial=0)).sum())
        Jr = Vt[:r]
        rhs_c = -(U[:, :r].T @ (Jdot @ qvel)) / S[:r]
        applied = np.zeros(m.nv)
        for a in info["actuated"]:
            applied[vadr[a]] = tau[a][i]
        K = np.block([[M, Jr.T], [Jr, np.zeros((r, r))]])
        sol = np.linalg.solve(K, np.concatenate([applied + passive - bias, rhs_c]))
        worst["forward"] = max(worst["forward"], np.abs(sol[: m.nv] - qacc).max() / (1 + np.abs(qacc).max()))
    assert worst["closure"] < 1e-9, worst
    assert worst["velocity"] < 1e-9, worst
    # q̈ of the passive joints is loopdyn's q̇ differentiated numerically (O(H⁴) error), and J̇q̇
    # MuJoCo's Jacobian's (O(h²)).
    assert worst["tree"] < 1e-8 * (1 + scale_tree), worst
    assert worst["forward"] < 1e-7, worst

    # MuJoCo's own simulation, driven by τ_c only (actuators off), from the first state.
    def simulate(with_tau):
        m.opt.timestep = H
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        # Stiffer than MuJoCo's default soft constraints (time constant 0.02 s), so that the
        # closed chain's drift stays far below the motion.
        m.eq_solref[:] = [2 * H, 1.0]
        m.eq_solimp[:, :3] = [0.9999, 0.9999, 0.001]
        mujoco.mj_resetData(m, d)
        for n in names:
            d.qpos[qadr[n]], d.qvel[vadr[n]] = q[n][0], dq[n][0]
        err = 0.0
        for i in range(N - 1):
            d.qfrc_applied[:] = 0
            if with_tau:
                for a in info["actuated"]:
                    # RK4's stages see the torque of the step's start: the mean over the step.
                    d.qfrc_applied[vadr[a]] = 0.5 * (tau[a][i] + tau[a][i + 1])
            mujoco.mj_step(m, d)
            err = max(err, max(abs(d.qpos[qadr[a]] - q[a][i + 1]) for a in info["actuated"]))
        return err

    followed, dropped = simulate(True), simulate(False)
    assert followed < 1e-4, (followed, dropped)
    assert dropped > 100 * followed, (followed, dropped)


def test_the_node_runs_an_mjcf_robot(start_node, replay, tmp_path):
    """`urdf_path` takes an MJCF file (told apart by its content): the node loads it and its
    ~/torques on a bag equal `loopdyn bag`'s on the same bag (whose τ_c the test above checks
    against MuJoCo)."""
    import make_bags
    from conftest import ZERO_LOSS

    robot = REPO / "tests" / "mjcf" / "slider_crank.xml"
    q0 = json.loads(run("inspect", "--json", robot))["reference"]["crank"]
    msgs = []
    for k in range(400):
        t = k * 1e-3
        q = {"crank": q0 + 0.2 * np.sin(3 * t)}
        dq = {"crank": 0.6 * np.cos(3 * t)}
        msgs.append((t, make_bags.joint_state(t, ["crank"], q, dq)))
    bag = tmp_path / "slider_crank_bag"
    make_bags.write(bag, msgs)
    node = start_node("-p", f"urdf_path:={robot}", *ZERO_LOSS)
    _, rec = replay(bag)
    assert "slider_crank" in node.output(), node.output()
    live = rec["/loopdyn/torques"]
    assert len(live) >= 398, len(live)
    out = tmp_path / "offline"
    params = tmp_path / "p.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    urdf_path: {robot}\n")
    run("bag", bag, out, "--params-file", params)
    offline = make_bags.by_stamp(out, "/loopdyn/torques")
    for _, m in live:
        o = offline[(m.header.stamp.sec, m.header.stamp.nanosec)]
        assert list(m.name) == ["crank"]
        np.testing.assert_allclose(np.asarray(m.effort), np.asarray(o.effort), rtol=1e-12, atol=1e-12)
