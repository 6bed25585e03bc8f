<!--
  hydroarm water scene: the arm of arm.xml on a seabed, in sea water.
  The medium here (density, viscosity) is MuJoCo's fluid; hydroarm.plant sets it
  from Water and the chosen hydrodynamics mode before compiling. This file ships in
  the package; the repository's models/scene.xml includes it for MuJoCo's viewer.
-->
<mujoco model="hydroarm scene">
  <include file="arm.xml"/>

  <option density="1025" viscosity="0.00108"/>

  <statistic center="0.3 0.3 0.3" extent="1.0"/>

  <visual>
    <headlight diffuse="0.5 0.55 0.6" ambient="0.25 0.3 0.35" specular="0 0 0"/>
    <rgba haze="0.05 0.25 0.4 1" fog="0.05 0.25 0.4 1"/>
    <map fogstart="2" fogend="8"/>
    <global azimuth="135" elevation="-20" offwidth="1280" offheight="720"/>
    <quality shadowsize="1024"/>
  </visual>

  <asset>
    <texture name="water" type="skybox" builtin="gradient" rgb1="0.1 0.35 0.55"
             rgb2="0.0 0.05 0.15" width="256" height="256"/>
    <texture name="sand" type="2d" builtin="checker" rgb1="0.55 0.5 0.38"
             rgb2="0.5 0.45 0.34" width="256" height="256" mark="random" markrgb="0.6 0.55 0.4"/>
    <material name="seabed" texture="sand" texrepeat="6 6" reflectance="0"/>
    <material name="path" rgba="0.1 0.9 0.3 0.8"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.6 0.65 0.7"/>
    <geom name="seabed" type="plane" size="3 3 0.1" pos="0 0 -0.2" material="seabed"
          contype="0" conaffinity="0"/>
    <camera name="front" pos="1.45 1.25 0.85" xyaxes="-0.616 0.788 0 -0.299 -0.234 0.925"/>
    <camera name="side" pos="0.35 1.9 0.45" xyaxes="-0.999 0.032 0 -0.003 -0.096 0.995"/>
    <camera name="top" pos="0.3 0.3 2.4" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
