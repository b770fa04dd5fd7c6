"""Reference values computed without loopdyn: Pinocchio's RNEA on the five-link robot's open
tree, the paper's eq. 9 (W of the parallelogram) and its appendix T[4], typed in numpy."""

import math
import pathlib

import numpy as np
import pinocchio as pin

REPO = pathlib.Path(__file__).resolve().parent.parent
FIVE_LINK = REPO / "urdf" / "five_link.urdf"
G = 9.81

# eq. 9: tau_c = W^T tau, tree joints 1..5, actuated 1, 2, 4.
W = np.array([[1, 0, 0], [0, 1, 0], [0, -1, 1], [0, 0, 1], [0, 1, -1]], dtype=float)
TREE = ["joint1", "joint2", "joint3", "joint4", "joint5"]


def closed(qa, dqa, ddqa):
    """Eq. 8: all five joints from the actuated (1, 2, 4)."""
    q1, q2, q4 = qa
    q = np.array([q1, q2, 2 * math.pi - q2 + q4, q4, q2 - q4])
    return q, W @ np.asarray(dqa, float), W @ np.asarray(ddqa, float)


class FiveLinkTree:
    """τ of the open tree by Pinocchio, in joint1..joint5 order; masses can be changed."""

    def __init__(self):
        self.model = pin.buildModelFromUrdf(str(FIVE_LINK))
        self.data = self.model.createData()
        self.vidx = [self.model.joints[self.model.getJointId(n)].idx_v for n in TREE]

    def tau(self, q, dq, ddq, model=None):
        model = model or self.model
        data = model.createData() if model is not self.model else self.data
        qp, v, a = np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv)
        for k, n in enumerate(TREE):
            j = model.joints[model.getJointId(n)]
            if j.nq == 2:
                qp[j.idx_q:j.idx_q + 2] = math.cos(q[k]), math.sin(q[k])
            else:
                qp[j.idx_q] = q[k]
            v[j.idx_v], a[j.idx_v] = dq[k], ddq[k]
        out = pin.rnea(model, data, qp, v, a)
        return np.array([out[i] for i in self.vidx])

    def d_tau_d_mass(self, link, q, dq, ddq):
        """∂τ/∂m of one link: τ is linear in the mass (centre of mass and inertia about it kept)."""
        m2 = self.model.copy()
        jid = m2.getJointId(TREE[int(link[-1]) - 1])
        inert = m2.inertias[jid]
        m2.inertias[jid] = pin.Inertia(inert.mass + 1.0, inert.lever, inert.inertia * 0)
        return self.tau(q, dq, ddq, m2) - self.tau(q, dq, ddq)


def t4(q, dq, ddq, m=(0, 2, 1, 1, 1, 1), l=(0, 2, 1, 1, 1, 1)):
    """The appendix's T[4] (1-based: q[1]..q[5])."""
    c, s, g = math.cos, math.sin, G
    return ((g * l[3] * m[3] * c(q[2] + q[3])) / 2 + (g * l[4] * m[4] * c(q[4])) / 2 + g * l[4] * m[5] * c(q[4])
            + (l[3] ** 2 * m[3] * ddq[2]) / 4 + (l[2] * l[3] * m[3] * c(q[3]) * ddq[2]) / 2 + (l[3] ** 2 * m[3] * ddq[3]) / 4
            + (l[4] ** 2 * m[4] * ddq[4]) / 4 + l[4] ** 2 * m[5] * ddq[4] + (l[4] * l[5] * m[5] * c(q[5]) * ddq[4]) / 2
            + (l[4] * l[5] * m[5] * c(q[5]) * ddq[5]) / 2 + (l[2] * l[3] * m[3] * dq[1] ** 2 * s(q[3])) / 4
            + (l[2] * l[3] * m[3] * dq[2] ** 2 * s(q[3])) / 2 + (l[3] ** 2 * m[3] * dq[1] ** 2 * s(2 * (q[2] + q[3]))) / 8
            + (l[2] * l[3] * m[3] * dq[1] ** 2 * s(2 * q[2] + q[3])) / 4
            + (l[4] ** 2 * m[4] * dq[1] ** 2 * s(2 * q[4])) / 8 + (l[4] ** 2 * m[5] * dq[1] ** 2 * s(2 * q[4])) / 2
            - (l[4] * l[5] * m[5] * dq[1] ** 2 * s(q[5])) / 4 - (l[4] * l[5] * m[5] * dq[4] ** 2 * s(q[5])) / 2
            - l[4] * l[5] * m[5] * dq[4] * dq[5] * s(q[5]) - (l[4] * l[5] * m[5] * dq[5] ** 2 * s(q[5])) / 2
            + (l[4] * l[5] * m[5] * dq[1] ** 2 * s(2 * q[4] + q[5])) / 4)


def fold_tolerance(q2, q4, base=1e-10):
    """The geometric closure's accuracy near the parallelogram's flat fold (see tests/paper.rs)."""
    return base * max(1.0, (0.1 / abs(math.sin(q2 - q4))) ** 3)
