<!--
  Scene for the uavrig rig: includes rig.xml and adds a floor, lights, cameras and the
  reference marker (a mocap body, massless and collision-free, so it never touches the dynamics).
-->
<mujoco model="uavrig scene">
  <include file="rig.xml"/>

  <statistic center="0 0 0.2" extent="2.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.35 0.35 0.35" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="90" elevation="-10" offwidth="1920" offheight="1080"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.22 0.26 0.3"
             rgb2="0.18 0.22 0.26" markrgb="0.32 0.36 0.4" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0 -3 4" dir="0 1 -1" directional="true"/>
    <!-- a finite floor with a coarse render grid: an infinite plane with a fine grid halves the
         frame rate under software GL (see docs/rendering.md) -->
    <geom name="floor" type="plane" size="12 8 1" pos="0 0 -1.95" material="groundplane"
          contype="0" conaffinity="0"/>
    <!-- frames the whole travel range (x, y in +-1 m) with the hanging load; uavrig.render moves it
         along its view axis so that the range fits any image aspect -->
    <camera name="front" pos="0 -4.6 0.6" xyaxes="1 0 0 0 0.2 1" fovy="45"/>
    <camera name="close" mode="targetbody" target="trolley" pos="0 -2.5 0"/>
    <body name="reference" mocap="true" pos="0 0 0">
      <geom name="reference_marker" type="sphere" size="0.035" rgba="0.1 0.9 0.3 0.35" group="2"/>
      <geom name="reference_ring" type="cylinder" size="0.08 0.002" euler="1.5708 0 0"
            rgba="0.1 0.9 0.3 0.25" group="2"/>
    </body>
  </worldbody>
</mujoco>
