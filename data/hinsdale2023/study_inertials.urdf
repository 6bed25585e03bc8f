<!-- The inertial facts of hkolano/UVMS-SysID-with-EAs urdf/blue_rov_hardware_fixedjaw.urdf
     (commit 18d9b2f, MIT licence, (c) 2023 Hannah Kolano): its links, inertials and
     joints unchanged; its visual and collision elements (meshes), materials and comments
     removed. Read by hydroarm.hinsdale.urdf. -->
<robot name="bluerov">
    <link name="vehicle_frame">
        <inertial>
            <mass value="25.14"/>
            <origin xyz="0 0 -.02"/>
            <inertia ixx="0.228" ixy="0" ixz="0" iyy=".381" iyz="0" izz="0.4185"/>
        </inertial> 
    </link>
    <link name="vehicle_ballast">
    </link>
    <joint name="frame_to_ballast" type="fixed">
        <parent link = "vehicle_frame"/>
        <child link = "vehicle_ballast"/>
        <origin rpy="0 0 0"/>
    </joint>
    <link name="vehicle_cans">
    </link>
    <joint name="frame_to_cans" type="fixed">
        <parent link = "vehicle_frame"/>
        <child link = "vehicle_cans"/>
        <origin rpy="0 0 0"/>
    </joint>
  <joint name="arm_to_vehicle" type="fixed">
    <origin rpy="0 0 0" xyz=".25 -.10965 0.005"/>
    <parent link="vehicle_frame"/>
    <child link="r5m_base_link"/>
  </joint>
  <link name="r5m_base_link">
    <inertial>
      <mass value="0.53"/> 
      <origin xyz="-0.075 -0.006 -0.003"/>
      <inertia ixx="0.000099" ixy="0.000139" ixz="0.000115" iyy="0.004334" iyz="0.000003" izz="0.004348"/>
    </inertial>
  </link>
  <joint name="r5m_joint5" type="revolute">
    <parent link="r5m_base_link"/>
    <child link="r5m_shoulder_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="9.0" lower="0.0" upper="6.2" velocity="0.5"/>
  </joint>
  <link name="r5m_shoulder_link">
    <inertial>
      <mass value="0.226"/>
      <origin xyz="0.005 -0.001 0.016"/>
      <inertia ixx="0.000196" ixy="0.000005" ixz="0.000054" iyy="0.000220" iyz="0.000003" izz="0.000067"/>
    </inertial>
  </link>
  <joint name="r5m_joint4" type="revolute">
    <parent link="r5m_shoulder_link"/>
    <child link="r5m_upper_arm_link"/>
    <origin rpy="1.57075 1.3 0" xyz="0.020 0 0.046"/>
    <axis xyz="0 0 1"/>
    <limit effort="9.0" lower="0.0" upper="3.5" velocity="0.5"/>
  </joint>
  <link name="r5m_upper_arm_link">
    <inertial>
      <mass value="0.630"/>
      <origin xyz="0.073 0.0 0.0"/>
      <inertia ixx="0.000087" ixy="-0.000076" ixz="-0.000010" iyy="0.004906" iyz="0.000000" izz="0.004929"/>
    </inertial>
  </link>
  <joint name="r5m_joint3" type="revolute">
    <parent link="r5m_upper_arm_link"/>
    <child link="r5m_forearm_link"/>
    <origin rpy="3.1415 0 1.3" xyz="0.15 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="9.0" lower="0.0" upper="3.5" velocity="0.5"/>
  </joint>
  <link name="r5m_forearm_link">
    <inertial>
      <mass value="0.147"/>
      <origin xyz="0.017 -0.026 -0.002"/>
      <inertia ixx="0.000127" ixy="-0.000061" ixz="-0.000001" iyy="0.000062" iyz="0.000000" izz="0.000163"/>
    </inertial>
  </link>
  <joint name="r5m_joint2" type="revolute">
    <parent link="r5m_forearm_link"/>
    <child link="r5m_wrist_link"/>
    <origin rpy="-1.57075 0.0 0" xyz="0.020 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="5.0" lower="0.0" upper="6.0" velocity="1.0"/>
  </joint>
  <link name="r5m_wrist_link">
    <inertial>
      <mass value="0.559"/>
      <origin xyz="0.0 0.003 -0.098"/>
      <inertia ixx="0.006152" ixy="-0.000002" ixz="-0.000004" iyy="0.006177" iyz="0.000000" izz="0.000079"/>
    </inertial>
  </link>
  <link name="r5m_jaw">
    <inertial>
      <mass value="0.01"/>
      <origin xyz="0. 0. 0."/>
      <inertia ixx="0.000010" ixy="0.0" ixz="0.0" iyy="0.000010" iyz="0.0" izz="0.000010"/>
    </inertial>
  </link>
  <joint name="r5m_joint_jaw" type="fixed">
    <parent link="r5m_wrist_link"/>
    <child link="r5m_jaw"/>
    <axis xyz="0 0 1"/>
    <origin rpy="0 0 0" xyz="0 0 -0.190"/>
  </joint>
  <link name="r5m_jaw1">
    <inertial>
      <mass value="0.05"/>
      <origin xyz="-.01 -0.045 0.0"/>
      <inertia ixx="0.000010" ixy="0.0" ixz="0.0" iyy="0.000010" iyz="0.0" izz="0.000010"/>
    </inertial>
  </link>
  <link name="r5m_jaw2">
    <inertial>
      <mass value="0.05"/>
      <origin xyz="0.01 -0.045 0.0"/>
      <inertia ixx="0.000010" ixy="0.0" ixz="0.0" iyy="0.000010" iyz="0.0" izz="0.000010"/>
    </inertial>
  </link>
  <joint name="r5m_joint1_1" type="fixed">
    <parent link="r5m_jaw"/>
    <child link="r5m_jaw2"/>
    <origin rpy="1.57075 0 0" xyz="-0.015 0 .05"/>
    <axis xyz="0 0 -1"/>
    <limit effort="5.0" lower="0.0" upper="0.5" velocity="0.5"/>
  </joint>
  <joint name="r5m_joint1_2" type="fixed">
    <parent link="r5m_jaw"/>
    <child link="r5m_jaw1"/>
    <origin rpy="1.57075 0 0" xyz="0.015 0 .05"/>
    <axis xyz="0 0 1"/>
    <limit effort="5.0" lower="0.0" upper="0.5" velocity="0.5"/>
  </joint>  
</robot>
