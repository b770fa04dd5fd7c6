<?xml version="1.0"?>
<!-- The paper's Fig. 2 robot (Table 2: m = 2, 1, 1, 1, 1 kg; l = 2, 1, 1, 1, 1 m).
     Link 1 is a vertical column turned by joint 1 about z (gravity -z). Joints 2 and 4 sit on
     its top, on the axis, with horizontal axes normal to the arm's plane; q2, q4 are elevations
     above the horizontal (rotation about -y takes x toward z). q3 is link 3's angle relative to
     link 2, q5 link 5's relative to link 4. Point masses at every link's centre.
     Geometric closure: loopdyn solves the passive joints 3 and 5 from the cut. -->
<robot name="five_link" xmlns:loop="https://github.com/loopdyn/urdf-loop">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="joint4" type="continuous">
    <parent link="link1"/>
    <child link="link4"/>
    <origin xyz="0 0 2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="joint5" type="continuous">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <!-- The virtual cut: the tips of links 3 and 5 are joined by a passive revolute joint. -->
  <loop:loop_joint name="cut35" type="revolute">
    <loop:parent link="link3" xyz="1 0 0" rpy="0 0 0"/>
    <loop:child link="link5" xyz="1 0 0" rpy="0 0 0"/>
    <loop:axis xyz="0 -1 0"/>
  </loop:loop_joint>
  <loop:actuated joints="joint1 joint2 joint4"/>
  <!-- An assembled parallelogram (q = 0 is folded flat, a singular configuration), with q3 on
       the branch of eq. 8: q3 = 2 pi - q2 + q4, q5 = q2 - q4. -->
  <loop:reference>
    <loop:position joint="joint2" value="1.5707963267948966"/>
    <loop:position joint="joint3" value="4.71238898038469"/>
    <loop:position joint="joint5" value="1.5707963267948966"/>
  </loop:reference>
</robot>
