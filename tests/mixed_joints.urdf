<?xml version="1.0"?>
<!-- Test robot for the joint shortcuts of src/model/joint.rs: principal, negative and general
     axes, revolute, continuous and prismatic joints, origins unrotated, turned about one axis
     and fully rotated, origins turned about the joint's own axis (j1, and j4 about a negative
     axis), a branch, and a fixed joint folding a link into its
     father. -->
<robot name="mixed_joints">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.1 0.05 0.3" rpy="0.1 0.2 0.0"/>
      <mass value="2.0"/>
      <inertia ixx="0.05" ixy="0.004" ixz="-0.003" iyy="0.06" iyz="0.002" izz="0.04"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 -0.1 0.05" rpy="0.0 0.0 0.3"/>
      <mass value="1.5"/>
      <inertia ixx="0.03" ixy="-0.002" ixz="0.001" iyy="0.04" iyz="0.003" izz="0.05"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="-0.05 0.1 0.2" rpy="0.4 0.0 0.0"/>
      <mass value="1.2"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0.002" iyy="0.03" iyz="-0.001" izz="0.025"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.1 0.1 -0.1" rpy="0.0 -0.5 0.2"/>
      <mass value="0.8"/>
      <inertia ixx="0.01" ixy="0.0005" ixz="0.0" iyy="0.015" iyz="0.001" izz="0.012"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.0 0.2 0.1" rpy="0.3 0.1 -0.2"/>
      <mass value="1.1"/>
      <inertia ixx="0.02" ixy="0.0" ixz="0.002" iyy="0.02" iyz="0.0" izz="0.03"/>
    </inertial>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0.05 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <mass value="0.6"/>
      <inertia ixx="0.01" ixy="-0.001" ixz="0.0" iyy="0.012" iyz="0.0005" izz="0.008"/>
    </inertial>
  </link>
  <link name="tool">
    <inertial>
      <origin xyz="0.0 0.05 0.1" rpy="0.2 0.3 0.1"/>
      <mass value="0.4"/>
      <inertia ixx="0.004" ixy="0.0002" ixz="0.0001" iyy="0.005" iyz="0.0" izz="0.003"/>
    </inertial>
  </link>
  <link name="link7">
    <inertial>
      <origin xyz="0.1 -0.05 0.0" rpy="0.0 0.6 0.0"/>
      <mass value="0.5"/>
      <inertia ixx="0.006" ixy="0.0" ixz="-0.0005" iyy="0.004" iyz="0.0003" izz="0.007"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.4"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.1 0.0 0.3" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.0 0.2 0.1" rpy="0.3 -0.4 0.5"/>
    <axis xyz="0.6 0.0 0.8"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.3 0.0 0.0" rpy="0.0 0.7 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <joint name="j5" type="continuous">
    <parent link="link1"/>
    <child link="link5"/>
    <origin xyz="0.0 -0.2 0.1" rpy="0.0 0.0 -1.2"/>
    <axis xyz="0.36 0.48 0.8"/>
  </joint>
  <joint name="j6" type="prismatic">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.2 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 -1.0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <joint name="tool_mount" type="fixed">
    <parent link="link4"/>
    <child link="tool"/>
    <origin xyz="0.1 0.1 0.0" rpy="0.2 0.1 0.0"/>
  </joint>
  <joint name="j7" type="revolute">
    <parent link="tool"/>
    <child link="link7"/>
    <origin xyz="0.0 0.0 0.15" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
</robot>
