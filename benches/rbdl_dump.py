"""A loop-annotated URDF (or a URDF+ file) as the text benches/rbdl_timing.cpp builds its RBDL model from: the
tree's bodies in topological order and the loop joints, every frame as a rotation matrix and a
translation. Read here with the standard library's XML parser, apart from loopdyn's reader, so
that the two programs share the file and nothing else.
usage: python3 benches/rbdl_dump.py ROBOT.urdf > model.txt
Lines:
  body JOINT LINK PARENT_LINK TYPE R(9) p(3) AXIS(3) MASS COM(3) I(9)
      TYPE: revolute | prismatic | fixed; R, p: the child frame in the parent link's frame
      (R row-major, child coordinates to parent); AXIS in the child frame; I about the centre
      of mass, in the link frame.
  loop NAME TYPE LINK R(9) p(3) LINK R(9) p(3) AXIS(3)
      frames P (on the first link) and C (on the second), in their links' frames; AXIS in P.
"""

import math
import sys
import xml.etree.ElementTree as ET

NS = "{https://github.com/loopdyn/urdf-loop}"


def numbers(text, default):
    return [float(x) for x in text.split()] if text else list(default)


def rpy_matrix(rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    # URDF: R = Rz(yaw) Ry(pitch) Rx(roll).
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def frame(el):
    """(R, p) of an element's xyz/rpy attributes (identity for None or none given)."""
    if el is None:
        return rpy_matrix([0, 0, 0]), [0.0, 0.0, 0.0]
    return rpy_matrix(numbers(el.get("rpy"), [0, 0, 0])), numbers(el.get("xyz"), [0, 0, 0])


def flat(m):
    return [x for row in m for x in row]


def fmt(v):
    return " ".join(repr(float(x)) for x in v)


def inertia(link):
    el = link.find("inertial")
    if el is None:
        return 0.0, [0.0] * 3, [0.0] * 9
    mass = float(el.find("mass").get("value"))
    r, com = frame(el.find("origin"))
    i = el.find("inertia")
    g = {k: float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    ic = [[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
          [g["ixz"], g["iyz"], g["izz"]]]
    # Into the link frame: R I Rᵀ.
    ri = [[sum(r[a][k] * ic[k][b] for k in range(3)) for b in range(3)] for a in range(3)]
    il = [[sum(ri[a][k] * r[b][k] for k in range(3)) for b in range(3)] for a in range(3)]
    return mass, com, flat(il)


def main():
    robot = ET.parse(sys.argv[1]).getroot()
    links = {l.get("name"): l for l in robot.findall("link")}
    joints = robot.findall("joint")
    children = {}
    parent_of = set()
    for j in joints:
        if j.find("mimic") is not None:
            sys.exit(f"joint {j.get('name')}: mimic joints are not dumped")
        children.setdefault(j.find("parent").get("link"), []).append(j)
        parent_of.add(j.find("child").get("link"))
    if robot.find(NS + "coupling") is not None or robot.find("coupling") is not None:
        sys.exit("couplings are not dumped")
    (root,) = [l for l in links if l not in parent_of]
    order, stack = [], [root]
    while stack:
        link = stack.pop(0)
        for j in children.get(link, []):
            order.append(j)
            stack.append(j.find("child").get("link"))
    for j in order:
        kind = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic",
                "fixed": "fixed"}[j.get("type")]
        r, p = frame(j.find("origin"))
        axis = numbers(j.find("axis").get("xyz") if j.find("axis") is not None else None, [1, 0, 0])
        n = math.sqrt(sum(a * a for a in axis))
        child = j.find("child").get("link")
        mass, com, il = inertia(links[child])
        print("body", j.get("name"), child, j.find("parent").get("link"), kind, fmt(flat(r)),
              fmt(p), fmt([a / n for a in axis]), fmt([mass]), fmt(com), fmt(il))
    # URDF+ loops: <predecessor link><origin/></predecessor>, <successor ...>, <axis/>.
    for lp in robot.findall("loop"):
        ends = []
        for tag in ("predecessor", "successor"):
            e = lp.find(tag)
            r, p = frame(e.find("origin"))
            ends.append(f"{e.get('link')} {fmt(flat(r))} {fmt(p)}")
        ax = lp.find("axis")
        axis = numbers(ax.get("xyz") if ax is not None else None, [1, 0, 0])
        n = math.sqrt(sum(a * a for a in axis))
        kind = {"continuous": "revolute"}.get(lp.get("type"), lp.get("type"))
        print("loop", lp.get("name"), kind, ends[0], ends[1], fmt([a / n for a in axis]))
    for lj in robot.findall(NS + "loop_joint"):
        ends = []
        for tag in ("parent", "child"):
            e = lj.find(NS + tag)
            r, p = frame(e)
            ends.append(f"{e.get('link')} {fmt(flat(r))} {fmt(p)}")
        ax = lj.find(NS + "axis")
        axis = numbers(ax.get("xyz") if ax is not None else None, [1, 0, 0])
        n = math.sqrt(sum(a * a for a in axis))
        print("loop", lj.get("name"), lj.get("type"), ends[0], ends[1], fmt([a / n for a in axis]))


main()
