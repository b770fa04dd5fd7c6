<!-- urdf/four_bar.urdf's crank-rocker, drawn assembled at qpos0 (the crank up), in MJCF: the
     coupler-rocker hinge is two connects on its axis. The crank's inertia comes from its geom,
     the coupler's from a rotated diagonal inertia, the rocker's from a full one; angles in
     degrees (MJCF's default). -->
<mujoco model="four_bar_mjcf">
  <default>
    <joint type="hinge" axis="0 -1 0" damping="0.05"/>
    <geom density="2700"/>
  </default>
  <worldbody>
    <body name="crank" axisangle="0 -1 0 90">
      <joint name="crank_joint" armature="0.01"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.02"/>
      <body name="coupler" pos="0.5 0 0" axisangle="0 -1 0 -72.11537146366514">
        <joint name="coupler_joint"/>
        <inertial pos="0.65 0.02 0" mass="2" diaginertia="0.001 0.2822 0.2822" euler="10 0 5"/>
      </body>
    </body>
    <body name="rocker" pos="1.2 0 0" axisangle="0 -1 0 87.63238179414722">
      <joint name="rocker_joint"/>
      <inertial pos="0.45 0 -0.02" mass="1.5" fullinertia="0.0008 0.1014 0.1014 0 0.0002 0"/>
    </body>
  </worldbody>
  <equality>
    <connect name="coupler_rocker" body1="coupler" body2="rocker" anchor="1.3 0 0"/>
    <connect name="coupler_rocker_2" body1="coupler" body2="rocker" anchor="1.3 -0.1 0"/>
  </equality>
  <actuator>
    <motor name="crank_motor" joint="crank_joint"/>
  </actuator>
</mujoco>
