<?xml version="1.0"?>
<!--
  UR3 (CB3) for drake_bridge.

  Joint origins, masses and limits follow ros-industrial's ur_description (ur3), as listed in
  the lab facts. Link inertias are solid-cylinder estimates with the listed masses. Visual and
  collision geometry are primitives (cylinders) sized like the real arm, so the arm looks
  like a UR3 in the overhead camera and in Meshcat without any mesh files.

  Frames: `base_link` (bottom of the base, on the joint-1 axis), `base` (the DH / controller
  base frame: base_link turned by pi about z, as in ur_description), `tool0` (the flange).
  Joint zero is the UR controller's zero.
-->
<robot name="ur3">
  <material name="ur_blue"><color rgba="0.36 0.55 0.75 1"/></material>
  <material name="ur_grey"><color rgba="0.78 0.80 0.82 1"/></material>
  <material name="ur_dark"><color rgba="0.25 0.25 0.27 1"/></material>

  <link name="base_link">
    <inertial>
      <mass value="2.0"/>
      <origin xyz="0 0 0.04"/>
      <inertia ixx="0.0030" ixy="0" ixz="0" iyy="0.0030" iyz="0" izz="0.0041"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.043"/>
      <geometry><cylinder radius="0.064" length="0.086"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.043"/>
      <geometry><cylinder radius="0.064" length="0.086"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1519" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56.0" velocity="3.141592653589793"/>
  </joint>

  <link name="shoulder_link">
    <inertial>
      <mass value="2.0"/>
      <origin xyz="0 0 0"/>
      <inertia ixx="0.00555" ixy="0" ixz="0" iyy="0.00555" iyz="0" izz="0.0036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0195"/>
      <geometry><cylinder radius="0.045" length="0.091"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0195"/>
      <geometry><cylinder radius="0.045" length="0.091"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.1198 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56.0" velocity="3.141592653589793"/>
  </joint>

  <link name="upper_arm_link">
    <inertial>
      <mass value="3.42"/>
      <origin xyz="0 0 0.121825"/>
      <inertia ixx="0.0200" ixy="0" ixz="0" iyy="0.0200" iyz="0" izz="0.006156"/>
    </inertial>
    <!-- Joint-2 housing, on the shoulder_lift axis. -->
    <visual>
      <origin xyz="0 -0.03 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 -0.03 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
    </collision>
    <!-- Upper-arm tube. -->
    <visual>
      <origin xyz="0 -0.03 0.1218"/>
      <geometry><cylinder radius="0.032" length="0.17"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.03 0.1218"/>
      <geometry><cylinder radius="0.032" length="0.17"/></geometry>
    </collision>
    <!-- Elbow housing. -->
    <visual>
      <origin xyz="0 -0.052 0.24365" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.036" length="0.115"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 -0.052 0.24365" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.036" length="0.115"/></geometry>
    </collision>
  </link>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.0925 0.24365" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="28.0" velocity="3.141592653589793"/>
  </joint>

  <link name="forearm_link">
    <inertial>
      <mass value="1.26"/>
      <origin xyz="0 0 0.106625"/>
      <inertia ixx="0.005909" ixy="0" ixz="0" iyy="0.005909" iyz="0" izz="0.002268"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.115"/>
      <geometry><cylinder radius="0.026" length="0.16"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.115"/>
      <geometry><cylinder radius="0.026" length="0.16"/></geometry>
    </collision>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.21325" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="12.0" velocity="6.283185307179586"/>
  </joint>

  <link name="wrist_1_link">
    <inertial>
      <mass value="0.8"/>
      <origin xyz="0 0 0"/>
      <inertia ixx="0.00128" ixy="0" ixz="0" iyy="0.00064" iyz="0" izz="0.00128"/>
    </inertial>
    <visual>
      <origin xyz="0 0.02 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.031" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0.02 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.031" length="0.09"/></geometry>
    </collision>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.08505 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="12.0" velocity="6.283185307179586"/>
  </joint>

  <link name="wrist_2_link">
    <inertial>
      <mass value="0.8"/>
      <origin xyz="0 0 0"/>
      <inertia ixx="0.00128" ixy="0" ixz="0" iyy="0.00128" iyz="0" izz="0.00064"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.031" length="0.085"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.031" length="0.085"/></geometry>
    </collision>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.08535" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="12.0" velocity="6.283185307179586"/>
  </joint>

  <link name="wrist_3_link">
    <inertial>
      <mass value="0.35"/>
      <origin xyz="0 0.06 0"/>
      <inertia ixx="0.000327" ixy="0" ixz="0" iyy="0.00028" iyz="0" izz="0.000327"/>
    </inertial>
    <visual>
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.031" length="0.093"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.031" length="0.093"/></geometry>
    </collision>
    <!-- Tool flange disk. -->
    <visual>
      <origin xyz="0 0.0785 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0225" length="0.007"/></geometry>
      <material name="ur_dark"/>
    </visual>
  </link>

  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="base"/>

  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0.0819 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="tool0"/>

  <!-- Harmonic-drive transmissions (ratio ~101). The rotor inertias are estimates; their
       reflected inertia (ratio^2 x rotor, 0.03-0.2 kg m^2) is what a real UR joint feels like
       to its servo, and keeps the light wrist links well conditioned under stiff gains. -->
  <transmission type="SimpleTransmission" name="shoulder_pan_trans">
    <actuator name="shoulder_pan_motor">
      <drake:rotor_inertia value="2e-05"/>
      <drake:gear_ratio value="101.0"/>
    </actuator>
    <joint name="shoulder_pan_joint"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="shoulder_lift_trans">
    <actuator name="shoulder_lift_motor">
      <drake:rotor_inertia value="2e-05"/>
      <drake:gear_ratio value="101.0"/>
    </actuator>
    <joint name="shoulder_lift_joint"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="elbow_trans">
    <actuator name="elbow_motor">
      <drake:rotor_inertia value="1e-05"/>
      <drake:gear_ratio value="101.0"/>
    </actuator>
    <joint name="elbow_joint"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="wrist_1_trans">
    <actuator name="wrist_1_motor">
      <drake:rotor_inertia value="3e-06"/>
      <drake:gear_ratio value="101.0"/>
    </actuator>
    <joint name="wrist_1_joint"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="wrist_2_trans">
    <actuator name="wrist_2_motor">
      <drake:rotor_inertia value="3e-06"/>
      <drake:gear_ratio value="101.0"/>
    </actuator>
    <joint name="wrist_2_joint"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="wrist_3_trans">
    <actuator name="wrist_3_motor">
      <drake:rotor_inertia value="3e-06"/>
      <drake:gear_ratio value="101.0"/>
    </actuator>
    <joint name="wrist_3_joint"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>

  <drake:collision_filter_group name="arm_adjacent_1">
    <drake:member link="base_link"/>
    <drake:member link="shoulder_link"/>
    <drake:member link="upper_arm_link"/>
    <drake:ignored_collision_filter_group name="arm_adjacent_1"/>
  </drake:collision_filter_group>
  <drake:collision_filter_group name="arm_adjacent_2">
    <drake:member link="upper_arm_link"/>
    <drake:member link="forearm_link"/>
    <drake:ignored_collision_filter_group name="arm_adjacent_2"/>
  </drake:collision_filter_group>
  <drake:collision_filter_group name="arm_wrist">
    <drake:member link="forearm_link"/>
    <drake:member link="wrist_1_link"/>
    <drake:member link="wrist_2_link"/>
    <drake:member link="wrist_3_link"/>
    <drake:ignored_collision_filter_group name="arm_wrist"/>
  </drake:collision_filter_group>
</robot>
