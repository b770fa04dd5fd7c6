<?xml version="1.0"?>
<!-- A four-axis palletizer (in the style of the large parallelogram palletizers): base yaw j1,
     lower arm j2, upper arm driven from the turret by crank j3 through a push-rod parallelogram,
     and a tool-levelling double parallelogram (turret - plate at the elbow - wrist) that keeps
     the flange horizontal; j4 turns the flange about the vertical. Three planar loops, six passive
     joints, full 3-D inertias (off-diagonal products, rotated inertial frames). Gravity -z. -->
<robot name="palletizer" xmlns:loop="https://github.com/loopdyn/urdf-loop">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="400"/>
      <inertia ixx="30" ixy="0" ixz="0" iyy="30" iyz="0" izz="40"/>
    </inertial>
  </link>
  <link name="turret">
    <inertial>
      <origin xyz="0.1 0 0.25" rpy="0 0 0"/>
      <mass value="250.0"/>
      <inertia ixx="20.0" ixy="0.5" ixz="-1.2" iyy="22.0" iyz="0.3" izz="18.0"/>
    </inertial>
  </link>
  <link name="lower_arm">
    <inertial>
      <origin xyz="0.02 0 0.6" rpy="0 0 0"/>
      <mass value="80.0"/>
      <inertia ixx="10.5" ixy="0.01" ixz="0.2" iyy="10.8" iyz="-0.05" izz="0.9"/>
    </inertial>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.55 0 0.03" rpy="0 0.05 0"/>
      <mass value="60.0"/>
      <inertia ixx="0.8" ixy="0.1" ixz="-0.3" iyy="14.0" iyz="0.02" izz="14.2"/>
    </inertial>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0.05 0 -0.1" rpy="0 0 0"/>
      <mass value="15.0"/>
      <inertia ixx="0.25" ixy="0.01" ixz="0.02" iyy="0.3" iyz="-0.01" izz="0.2"/>
    </inertial>
  </link>
  <link name="flange">
    <inertial>
      <origin xyz="0.02 0.01 -0.2" rpy="0.1 -0.05 0.2"/>
      <mass value="40.0"/>
      <inertia ixx="1.2" ixy="0.05" ixz="0.0" iyy="1.1" iyz="0.0" izz="0.9"/>
    </inertial>
  </link>
  <link name="plate">
    <inertial>
      <origin xyz="-0.1 0.05 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.08" ixy="0.0" ixz="0.01" iyy="0.1" iyz="0.0" izz="0.06"/>
    </inertial>
  </link>
  <link name="levelling_rod2">
    <inertial>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.01" ixy="0.0" ixz="0.0" iyy="1.28" iyz="0.0" izz="1.28"/>
    </inertial>
  </link>
  <link name="crank">
    <inertial>
      <origin xyz="-0.15 0 0" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="0.05" ixy="0.0" ixz="0.0" iyy="0.3" iyz="0.0" izz="0.3"/>
    </inertial>
  </link>
  <link name="push_rod">
    <inertial>
      <origin xyz="0 0 0.625" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="1.3" ixy="0.0" ixz="0.0" iyy="1.3" iyz="0.0" izz="0.005"/>
    </inertial>
  </link>
  <link name="levelling_rod1">
    <inertial>
      <origin xyz="0 0 0.625" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.8" ixy="0.0" ixz="0.0" iyy="0.8" iyz="0.0" izz="0.004"/>
    </inertial>
  </link>
  <link name="tool0"/>
  <joint name="j1_base" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="5000" velocity="2"/>
  </joint>
  <joint name="j2_lower_arm" type="revolute">
    <parent link="turret"/>
    <child link="lower_arm"/>
    <origin xyz="0.35 0 0.75" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14" upper="3.14" effort="5000" velocity="2"/>
  </joint>
  <joint name="j3_elbow" type="continuous">
    <parent link="lower_arm"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 1.25" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="wrist_pitch" type="continuous">
    <parent link="upper_arm"/>
    <child link="wrist"/>
    <origin xyz="1.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="j4_flange" type="revolute">
    <parent link="wrist"/>
    <child link="flange"/>
    <origin xyz="0.1 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="5000" velocity="2"/>
  </joint>
  <joint name="plate_joint" type="continuous">
    <parent link="lower_arm"/>
    <child link="plate"/>
    <origin xyz="0 0 1.25" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="levelling_rod2_joint" type="continuous">
    <parent link="plate"/>
    <child link="levelling_rod2"/>
    <origin xyz="0 -0.15 0.3" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="j3_crank" type="revolute">
    <parent link="turret"/>
    <child link="crank"/>
    <origin xyz="0.35 0.2 0.75" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14" upper="3.14" effort="5000" velocity="2"/>
  </joint>
  <joint name="push_rod_joint" type="continuous">
    <parent link="crank"/>
    <child link="push_rod"/>
    <origin xyz="-0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="levelling_rod1_joint" type="continuous">
    <parent link="turret"/>
    <child link="levelling_rod1"/>
    <origin xyz="0.1 -0.2 0.95" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 -0.35" rpy="3.141592653589793 0 0"/>
  </joint>
  <!-- Arm parallelogram: the push rod joins the crank to the upper arm's rear lever. -->
  <loop:loop_joint name="push_rod_cut" type="revolute">
    <loop:parent link="push_rod" xyz="0 0 1.25" rpy="0 0 0"/>
    <loop:child link="upper_arm" xyz="-0.4 0.2 0" rpy="0 0 0"/>
    <loop:axis xyz="0 -1 0"/>
  </loop:loop_joint>
  <!-- Levelling, lower half: rod 1 keeps the elbow plate parallel to the turret. -->
  <loop:loop_joint name="levelling_cut1" type="revolute">
    <loop:parent link="levelling_rod1" xyz="0 0 1.25" rpy="0 0 0"/>
    <loop:child link="plate" xyz="-0.25 -0.2 0.2" rpy="0 0 0"/>
    <loop:axis xyz="0 -1 0"/>
  </loop:loop_joint>
  <!-- Levelling, upper half: rod 2 keeps the wrist parallel to the plate. -->
  <loop:loop_joint name="levelling_cut2" type="revolute">
    <loop:parent link="levelling_rod2" xyz="1.6 0 0" rpy="0 0 0"/>
    <loop:child link="wrist" xyz="0 -0.15 0.3" rpy="0 0 0"/>
    <loop:axis xyz="0 -1 0"/>
  </loop:loop_joint>
  <loop:actuated joints="j1_base j2_lower_arm j3_crank j4_flange"/>
</robot>
