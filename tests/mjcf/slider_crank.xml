<!-- A slider-crank in the x-z plane (gravity -z) with a flywheel geared 3:1 to the crank: a
     ball cut between sites on the rod's tip and the slider (drawn only roughly assembled, so
     loopdyn closes it from qpos0), a slide joint, the flywheel as a first-order <joint>
     equality, a payload welded to the slider, inertias from geoms, default classes, a frame
     and z-y-x Euler angles in degrees. -->
<mujoco model="slider_crank">
  <compiler angle="degree" eulerseq="zyx"/>
  <option gravity="0 0 -9.81" timestep="0.0005"/>
  <default>
    <joint damping="0.02"/>
    <default class="bar">
      <joint type="hinge" axis="0 1 0"/>
      <geom type="box" density="1200"/>
    </default>
  </default>
  <worldbody>
    <geom type="plane" size="2 2 0.1"/>
    <body name="crank" childclass="bar" euler="0 -60 0">
      <joint name="crank" armature="0.02"/>
      <geom size="0.15 0.02 0.01" pos="0.15 0 0"/>
      <body name="flywheel">
        <joint name="fly" damping="0.01"/>
        <geom type="cylinder" size="0.1 0.01" euler="0 0 90" density="7800"/>
      </body>
      <frame pos="0.3 0 0" euler="0 41 0">
        <body name="rod">
          <joint name="rod"/>
          <geom size="0.4 0.015 0.015" pos="0.4 0 0"/>
          <geom type="sphere" size="0.03" pos="0.8 0 0"/>
          <site name="rod_tip" pos="0.8 0 0"/>
        </body>
      </frame>
    </body>
    <body name="slider" pos="0.9066 0 0">
      <joint name="slide" type="slide" axis="1 0 0"/>
      <geom type="ellipsoid" size="0.06 0.04 0.03" density="2000"/>
      <site name="slider_pin" pos="0 0 0"/>
      <body pos="0 0 0.05">
        <geom type="box" size="0.05 0.05 0.02" density="8000"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="pin" site1="rod_tip" site2="slider_pin"/>
    <joint name="gear" joint1="fly" joint2="crank" polycoef="0 3 0 0 0"/>
  </equality>
  <actuator>
    <position name="servo" joint="crank" kp="50"/>
  </actuator>
</mujoco>
