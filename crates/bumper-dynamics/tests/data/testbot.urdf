<?xml version="1.0"?>
<!-- A small robot written for bumper's tests (license: as the project). It exercises what the
     bundled robots do not: a continuous joint, tilted joint axes, rotated inertia frames, rotated
     joint origins, a prismatic joint deep in a chain, fixed chains with mass, a massless frame link,
     and child joints whose file order differs from their name order. -->
<robot name="testbot">
  <link name="torso">
    <inertial>
      <origin xyz="0.05 -0.02 0.01" rpy="0.1 -0.2 0.3"/>
      <mass value="5.0"/>
      <inertia ixx="0.12" ixy="0.01" ixz="-0.005" iyy="0.2" iyz="0.002" izz="0.18"/>
    </inertial>
  </link>
  <!-- listed first in the file, but "z_arm" sorts after "a_leg" -->
  <joint name="z_arm_yaw" type="continuous">
    <parent link="torso"/>
    <child link="arm1"/>
    <origin xyz="0.2 0.0 0.15" rpy="0 0 0.4"/>
    <axis xyz="0 0.6 0.8"/>
  </joint>
  <link name="arm1">
    <inertial>
      <origin xyz="0.0 0.05 0.1" rpy="0.5 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.01" ixy="0.0" ixz="0.0" iyy="0.012" iyz="0.001" izz="0.005"/>
    </inertial>
  </link>
  <joint name="z_arm_mount" type="fixed">
    <parent link="arm1"/>
    <child link="arm_mount"/>
    <origin xyz="0.0 0.0 0.2" rpy="0.3 0.2 -0.1"/>
  </joint>
  <link name="arm_mount">
    <inertial>
      <origin xyz="0.01 0.0 0.02" rpy="0 0.7 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.002" ixy="0.0001" ixz="0.0" iyy="0.003" iyz="0.0" izz="0.0025"/>
    </inertial>
  </link>
  <joint name="z_arm_pitch" type="revolute">
    <parent link="arm_mount"/>
    <child link="arm2"/>
    <origin xyz="0.0 0.03 0.05" rpy="1.5707963267948966 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0" upper="2.0" effort="30" velocity="3"/>
  </joint>
  <link name="arm2">
    <inertial>
      <origin xyz="0.15 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/>
    </inertial>
  </link>
  <joint name="z_arm_slide" type="prismatic">
    <parent link="arm2"/>
    <child link="arm3"/>
    <origin xyz="0.3 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.8 0 0.6"/>
    <limit lower="-0.1" upper="0.2" effort="100" velocity="0.5"/>
  </joint>
  <link name="arm3">
    <inertial>
      <origin xyz="0.05 0.01 0.0" rpy="0 0 0.2"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="z_arm_tool" type="fixed">
    <parent link="arm3"/>
    <child link="tool"/>
    <origin xyz="0.1 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
  <joint name="a_leg_hip" type="revolute">
    <parent link="torso"/>
    <child link="thigh"/>
    <origin xyz="-0.1 0.1 -0.05" rpy="0.2 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="50" velocity="5"/>
  </joint>
  <link name="thigh">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="a_leg_knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="0.0" effort="50" velocity="5"/>
  </joint>
  <link name="shank">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0006"/>
    </inertial>
  </link>
  <joint name="a_leg_foot" type="fixed">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
  </joint>
  <link name="foot">
    <inertial>
      <mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>
    </inertial>
  </link>
</robot>
