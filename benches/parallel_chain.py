"""Writes a planar parallel chain with one loop, as a loop-annotated URDF: the robots of GRBDA's
Benchmarking/urdfs/parallel_chains/Implicit (depthD/loop_sizeL.urdf, in URDF+), rebuilt at any
depth and loop size for benches/compare_closed.sh.

Two serial chains of DEPTH unit links (link_1_j, link_2_j; joints about z, 1 m apart at the
base) whose first K = (LOOP_SIZE - 1) / 2 levels are closed by a connecting rod from the tip of
link_1_K to the tip of link_2_K: a loop of LOOP_SIZE moving links. The independent (actuated)
joints are, as in GRBDA's files, every joint except joint_2_1, the rod's joint and the cut.
usage: python3 benches/parallel_chain.py DEPTH LOOP_SIZE > robot.urdf
"""

import sys

INERTIAL = """    <inertial>
      <mass value="0.25"/>
      <origin rpy="0 0 0" xyz="0 0.5 0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/>
    </inertial>"""


def joint(name, parent, child, xyz):
    return f"""  <link name="{child}">
{INERTIAL}
  </link>
  <joint name="{name}" type="revolute">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{xyz}"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" lower="-10" upper="10" velocity="1.0"/>
  </joint>"""


def main():
    depth, loop_size = int(sys.argv[1]), int(sys.argv[2])
    k = (loop_size - 1) // 2
    if loop_size < 3 or loop_size % 2 == 0 or k > depth:
        sys.exit("LOOP_SIZE must be odd, at least 3 and at most 2 * DEPTH + 1")
    out = [f'<robot name="parallel_chain_d{depth}_l{loop_size}" '
           'xmlns:loop="https://github.com/loopdyn/urdf-loop">', '  <link name="base"/>']
    actuated = []
    for level in range(1, depth + 1):
        for side in (1, 2):
            parent = "base" if level == 1 else f"link_{side}_{level - 1}"
            xyz = ("0 0 0" if side == 1 else "1.0 0 0") if level == 1 else "0 1.0 0"
            out.append(joint(f"joint_{side}_{level}", parent, f"link_{side}_{level}", xyz))
            if (side, level) != (2, 1):
                actuated.append(f"joint_{side}_{level}")
        if level == k:
            out.append(joint("connecting_rod_joint", f"link_1_{k}", "connecting_rod", "0 1.0 0"))
    out.append(f"""  <loop:loop_joint name="position_{k}" type="revolute">
    <loop:parent link="connecting_rod" xyz="1.0 0 0"/>
    <loop:child link="link_2_{k}" xyz="0 1.0 0"/>
    <loop:axis xyz="0 0 1"/>
  </loop:loop_joint>""")
    out.append(f'  <loop:actuated joints="{" ".join(actuated)}"/>')
    out.append("</robot>")
    print("\n".join(out))


main()
