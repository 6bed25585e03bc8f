<!--
  hydroarm UVMS: the arm of arm.xml mounted under a BlueROV2-Heavy-class vehicle.

  The vehicle is one body on a free joint; its frame is FLU (x forward, y left, z up)
  with its origin at the centre of origin CO (= its centre of gravity in the
  identification used, von Benzon et al. 2022). The arm is attached whole from
  arm.xml (bodies, actuators, sensors) under the frame `arm_mount`, its names
  prefixed `arm/`. How every number was derived: models/README.md in the repository
  and hydroarm.uvms.params, which the plant (hydroarm.uvms.plant) writes into this
  model before compiling (the values here are those of the defaults; a test holds
  them equal). The eight thrusters are MuJoCo actuators on sites whose z axis is the
  direction of positive thrust: ctrl is the commanded thrust [N], delivered through
  a first-order lag (dyntype filter, time constant dynprm) within the T200's limits.
  The trim foam's size and place depend on the payload: the plant sets them.
-->
<mujoco model="hydroarm uvms">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="RK4"/>

  <default>
    <default class="vehicle">
      <geom type="box" contype="0" conaffinity="0" group="2" material="frame"/>
      <site group="4" size="0.01" rgba="0 0.6 1 1"/>
      <default class="thruster">
        <geom type="cylinder" size="0.05 0.035" material="thruster"/>
        <site size="0.015 0.04" type="cylinder" rgba="1 0.3 0 1"/>
        <general dyntype="filter" dynprm="0.1" gaintype="fixed" gainprm="1" gear="0 0 1 0 0 0"
                 biastype="none" ctrlrange="-40.2073 51.4849"/>
      </default>
    </default>
  </default>

  <asset>
    <model name="arm" file="arm.xml"/>
    <material name="frame" rgba="0.12 0.12 0.14 1" specular="0.2"/>
    <material name="tube" rgba="0.75 0.78 0.8 0.9" specular="0.5"/>
    <material name="thruster" rgba="0.1 0.1 0.1 1" specular="0.3"/>
    <material name="foam" rgba="0.95 0.8 0.1 1" specular="0.05"/>
    <material name="lead" rgba="0.3 0.3 0.33 1" specular="0.2"/>
  </asset>

  <worldbody>
    <body name="vehicle" pos="0 0 1" childclass="vehicle">
      <freejoint name="vehicle"/>
      <inertial pos="0 0 0" mass="13.5" diaginertia="0.26 0.23 0.37"/>
      <!-- the frame: two side plates, a top and a bottom bar, the electronics tube -->
      <geom name="hull" type="box" size="0.2285 0.2875 0.127" rgba="0 0 0 0" group="5"/>
      <geom name="plate_left" size="0.2285 0.006 0.11" pos="0 0.28 0"/>
      <geom name="plate_right" size="0.2285 0.006 0.11" pos="0 -0.28 0"/>
      <geom name="bar_top" size="0.03 0.28 0.01" pos="-0.15 0 0.1"/>
      <geom name="bar_bottom" size="0.03 0.28 0.01" pos="0.15 0 -0.11"/>
      <geom name="tube" type="cylinder" size="0.065 0.17" pos="0 0 0.04" zaxis="1 0 0"
            material="tube"/>
      <!-- the paper arm's mount: a visual bracket (the inertial overrides its mass) from
           the frame's bottom to the top of the arm's pedestal at `arm_mount`; the plant
           moves it with the mount and deletes it with arm.xml's arm when another arm
           (or none) rides the vehicle -->
      <geom name="strut" size="0.02 0.02 0.1" pos="-0.25 0 -0.2" material="thruster"/>
      <!-- the trim (hydroarm.uvms.params.Trim): sized and placed by the plant for the
           payload; massless here (the plant adds their mass to the vehicle's) -->
      <geom name="foam" size="0.13 0.13 0.06" pos="0 0 0.25" material="foam" density="0"/>
      <geom name="ballast" size="0.08 0.08 0.04" pos="0 0 -0.2" material="lead" density="0"/>
      <site name="vehicle_co" pos="0 0 0"/>
      <site name="vehicle_cob" pos="0 0 0.01"/>
      <site name="vehicle_imu" pos="0 0 0"/>
      <!-- thrusters 1-4 horizontal (vectored at 45 deg), 5-8 vertical: von Benzon et al.
           2022, Appendix A, converted from FRD to FLU; zaxis = positive thrust -->
      <geom name="thruster1" class="thruster" pos="0.156 -0.111 -0.085" zaxis="0.70710678 0.70710678 0"/>
      <site name="thruster1" class="thruster" pos="0.156 -0.111 -0.085" zaxis="0.70710678 0.70710678 0"/>
      <geom name="thruster2" class="thruster" pos="0.156 0.111 -0.085" zaxis="0.70710678 -0.70710678 0"/>
      <site name="thruster2" class="thruster" pos="0.156 0.111 -0.085" zaxis="0.70710678 -0.70710678 0"/>
      <geom name="thruster3" class="thruster" pos="-0.156 -0.111 -0.085" zaxis="-0.70710678 0.70710678 0"/>
      <site name="thruster3" class="thruster" pos="-0.156 -0.111 -0.085" zaxis="-0.70710678 0.70710678 0"/>
      <geom name="thruster4" class="thruster" pos="-0.156 0.111 -0.085" zaxis="-0.70710678 -0.70710678 0"/>
      <site name="thruster4" class="thruster" pos="-0.156 0.111 -0.085" zaxis="-0.70710678 -0.70710678 0"/>
      <geom name="thruster5" class="thruster" pos="0.12 -0.218 0"/>
      <site name="thruster5" class="thruster" pos="0.12 -0.218 0"/>
      <geom name="thruster6" class="thruster" pos="0.12 0.218 0"/>
      <site name="thruster6" class="thruster" pos="0.12 0.218 0"/>
      <geom name="thruster7" class="thruster" pos="-0.12 -0.218 0"/>
      <site name="thruster7" class="thruster" pos="-0.12 -0.218 0"/>
      <geom name="thruster8" class="thruster" pos="-0.12 0.218 0"/>
      <site name="thruster8" class="thruster" pos="-0.12 0.218 0"/>
      <camera name="chase" pos="-1.6 -1.3 0.7" xyaxes="0.63 -0.78 0 0.25 0.2 0.95" mode="track"/>
      <frame name="arm_mount" pos="-0.25 0 -0.35">
        <attach model="arm" body="base" prefix="arm/"/>
      </frame>
    </body>
  </worldbody>

  <actuator>
    <general name="thruster1" site="thruster1" class="thruster"/>
    <general name="thruster2" site="thruster2" class="thruster"/>
    <general name="thruster3" site="thruster3" class="thruster"/>
    <general name="thruster4" site="thruster4" class="thruster"/>
    <general name="thruster5" site="thruster5" class="thruster"/>
    <general name="thruster6" site="thruster6" class="thruster"/>
    <general name="thruster7" site="thruster7" class="thruster"/>
    <general name="thruster8" site="thruster8" class="thruster"/>
  </actuator>

  <sensor>
    <framepos name="vehicle_pos" objtype="site" objname="vehicle_co"/>
    <framequat name="vehicle_quat" objtype="site" objname="vehicle_co"/>
    <velocimeter name="vehicle_linvel" site="vehicle_imu"/>
    <gyro name="vehicle_angvel" site="vehicle_imu"/>
    <actuatorfrc name="thruster1_force" actuator="thruster1"/>
    <actuatorfrc name="thruster2_force" actuator="thruster2"/>
    <actuatorfrc name="thruster3_force" actuator="thruster3"/>
    <actuatorfrc name="thruster4_force" actuator="thruster4"/>
    <actuatorfrc name="thruster5_force" actuator="thruster5"/>
    <actuatorfrc name="thruster6_force" actuator="thruster6"/>
    <actuatorfrc name="thruster7_force" actuator="thruster7"/>
    <actuatorfrc name="thruster8_force" actuator="thruster8"/>
  </sensor>

  <keyframe>
    <!-- the vehicle level 1 m above the origin, the arm at its home pose -->
    <key name="home" qpos="0 0 1 1 0 0 0 0 0.78539816339744828 -1.5707963267948966"/>
  </keyframe>
</mujoco>
