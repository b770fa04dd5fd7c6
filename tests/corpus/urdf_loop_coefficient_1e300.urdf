<?xml version="1.0"?>
<!-- A general planar four-bar (crank-rocker, Grashof) in the x-z plane, gravity -z: ground pivots
     O = (0, 0, 0) and O' = (1.2, 0, 0); crank 0.5 m, coupler 1.3 m, rocker 0.9 m, all
     angles about -y (x toward z). The crank is actuated; the coupler and rocker joints are
     passive, fixed by the cut between the coupler's and the rocker's tips. Unequal links make
     W change with q, so the J'q' term of the closure matters. -->
<robot name="four_bar" xmlns:loop="https://github.com/loopdyn/urdf-loop">
  <link name="base_link"/>
  <link name="crank">
    <inertial>
      <origin xyz="0.25 0 0.01" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0213" iyz="0" izz="0.0213"/>
    </inertial>
  </link>
  <link name="coupler">
    <inertial>
      <origin xyz="0.65 0.02 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001" ixy="0.0001" ixz="0" iyy="0.2822" iyz="0" izz="0.2822"/>
    </inertial>
  </link>
  <link name="rocker">
    <inertial>
      <origin xyz="0.45 0 -0.02" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0008" ixy="0" ixz="0.0002" iyy="0.1014" iyz="0" izz="0.1014"/>
    </inertial>
  </link>
  <joint name="crank_joint" type="continuous">
    <parent link="base_link"/>
    <child link="crank"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="coupler_joint" type="continuous">
    <parent link="crank"/>
    <child link="coupler"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="rocker_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rocker"/>
    <origin xyz="1.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <loop:loop_joint name="coupler_rocker" type="revolute">
    <loop:parent link="coupler" xyz="1.3 0 0" rpy="0 0 0"/>
    <loop:child link="rocker" xyz="0.9 0 0" rpy="0 0 0"/>
    <loop:axis xyz="0 -1 0"/>
  </loop:loop_joint>
  <loop:actuated joints="crank_joint"/>
  <!-- The open assembly with the crank up. -->
  <loop:reference>
    <loop:position joint="crank_joint" value="1e300"/>
    <loop:position joint="coupler_joint" value="-1.258650673339719"/>
    <loop:position joint="rocker_joint" value="1.5294735936726047"/>
  </loop:reference>
</robot>
