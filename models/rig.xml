<!--
  uavrig laboratory rig: horizontal rail, vertical guide, trolley, planar quadrotor on a hinge,
  rope pendulum with a load on a hinge. Model only (no floor, lights or cameras: see scene.xml).

  Every physical value in this file (masses, inertias, lengths, damping, motor range) is a
  placeholder of the right shape: uavrig.plant.build_spec() overwrites each one from a
  uavrig.params.Params object through mujoco.MjSpec before compiling, so the numbers live in
  one place only (uavrig/params.py). See models/README.md.

  Frame: world x is the rail (thesis x), world z is up (thesis y); the motion is in the x-z plane
  and all hinges turn about -y, so that a positive angle moves the body's lower end towards +x, as
  in the thesis.
-->
<mujoco model="uavrig">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <joint armature="0" frictionloss="0"/>
    <site group="3"/>
    <default class="frame">
      <geom rgba="0.55 0.57 0.6 1"/>
    </default>
    <default class="moving">
      <geom rgba="0.2 0.35 0.7 1"/>
    </default>
  </default>

  <worldbody>
    <!-- the rig stands at the trolley's start height; y = 0 of the thesis is z = 0 of this frame -->
    <body name="rig" pos="0 0 0">
      <geom name="rail" class="frame" type="box" size="1.3 0.02 0.02" pos="0 0 1.25"/>
      <body name="guide">
        <joint name="x" type="slide" axis="1 0 0" range="-1 1" damping="0.1"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <geom name="guide_bar" class="frame" type="box" size="0.015 0.015 1.2" pos="0 0.05 0.05"/>
        <geom name="guide_carriage" class="frame" type="box" size="0.06 0.03 0.03" pos="0 0.0 1.25"/>
        <body name="trolley">
          <joint name="y" type="slide" axis="0 0 1" range="-1 1" damping="0.1"/>
          <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
          <geom name="trolley_box" class="moving" type="box" size="0.05 0.03 0.05" pos="0 0.03 0"/>
          <body name="quadrotor">
            <joint name="theta" type="hinge" axis="0 -1 0" damping="0.01"/>
            <inertial pos="0 0 -0.1" mass="1" diaginertia="0.01 0.01 0.01"/>
            <geom name="hanger" type="capsule" size="0.008" fromto="0 0 0 0 0 -0.1" rgba="0.3 0.3 0.3 1"/>
            <geom name="arms" type="box" size="0.2 0.012 0.01" pos="0 0 -0.1" rgba="0.15 0.15 0.15 1"/>
            <geom name="hub" type="cylinder" size="0.04 0.02" pos="0 0 -0.1" rgba="0.9 0.5 0.1 1"/>
            <geom name="prop_left" type="cylinder" size="0.127 0.004" pos="-0.2 0 -0.07" rgba="0.9 0.1 0.1 0.55"/>
            <geom name="prop_right" type="cylinder" size="0.127 0.004" pos="0.2 0 -0.07" rgba="0.1 0.8 0.1 0.55"/>
            <site name="thrust_left" pos="-0.2 0 -0.1"/>
            <site name="thrust_right" pos="0.2 0 -0.1"/>
            <body name="pendulum" pos="0 0 -0.1">
              <joint name="phi" type="hinge" axis="0 -1 0" damping="0.01"/>
              <inertial pos="0 0 -0.5" mass="1" diaginertia="0.01 0.01 0.01"/>
              <geom name="rope" type="capsule" size="0.004" fromto="0 0 0 0 0 -0.5" rgba="0.85 0.8 0.6 1"/>
              <geom name="load" type="sphere" size="0.05" pos="0 0 -0.5" rgba="0.8 0.2 0.2 1"/>
              <site name="load" pos="0 0 -0.5"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- theta + phi_rel = absolute pendulum angle; damped only under the 'absolute' convention -->
    <fixed name="phi_absolute" damping="0">
      <joint joint="theta" coef="1"/>
      <joint joint="phi" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- one propeller each: a force along the body axis (site z), 0..thrust_max -->
    <general name="motor_left" site="thrust_left" gear="0 0 1 0 0 0" ctrlrange="0 1"/>
    <general name="motor_right" site="thrust_right" gear="0 0 1 0 0 0" ctrlrange="0 1"/>
  </actuator>

  <sensor>
    <jointpos name="x" joint="x"/>
    <jointpos name="y" joint="y"/>
    <jointpos name="theta" joint="theta"/>
    <jointpos name="phi_rel" joint="phi"/>
  </sensor>
</mujoco>
