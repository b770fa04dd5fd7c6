<!-- A spatial single-loop mechanism of seven hinges closed by a weld (six constraints, one
     degree of freedom): two arms from the ground whose tips are welded where they are at
     qpos0. Arm A's first body has two joints (a hinge about z, then one about y through
     another point), later axes come from quat, xyaxes and zaxis; inertias are explicit. The
     first joint is driven by a general actuator. Angles in radians. -->
<mujoco model="weld_loop">
  <compiler angle="radian"/>
  <worldbody>
    <body name="a1" pos="0 0 0.1">
      <joint name="a1z" axis="0 0 1"/>
      <joint name="a1y" axis="0 1 0" pos="0 0 0.15"/>
      <inertial pos="0.1 0 0.2" mass="1.2" diaginertia="0.004 0.012 0.011"/>
      <body name="a2" pos="0.3 0 0.25" xyaxes="0 1 0 -1 0 0.2">
        <joint name="a2x" axis="1 0 0"/>
        <inertial pos="0.15 0.02 0" mass="0.8" fullinertia="0.001 0.006 0.0065 0.0001 0 0.0002"/>
        <body name="a3" pos="0.3 0 0" quat="0.9 0.1 0.3 -0.2">
          <joint name="a3" axis="1 1 0"/>
          <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.0005 0.002 0.002" quat="1 0.2 0 0"/>
        </body>
      </body>
    </body>
    <body name="b1" pos="0.7 0.2 0">
      <joint name="b1z" axis="0 0 1"/>
      <inertial pos="0 0 0.15" mass="1" diaginertia="0.008 0.008 0.001"/>
      <body name="b2" pos="0 0 0.3" zaxis="0.88 -0.53 -0.19">
        <joint name="b2"/>
        <inertial pos="-0.1 0.05 0.05" mass="0.7" diaginertia="0.003 0.003 0.0008"/>
        <body name="b3" pos="-0.13 -0.27 0.07">
          <joint name="b3" axis="0.43 -0.02 0.35"/>
          <inertial pos="0 0 0" mass="0.4" diaginertia="0.0004 0.0004 0.0004"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <weld name="tips" body1="a3" body2="b3"/>
  </equality>
  <actuator>
    <general name="drive" joint="a1z"/>
  </actuator>
</mujoco>
