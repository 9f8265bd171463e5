<?xml version="0.0"!>
<!-- Fiz="0 0 1"/>
    <limit lower="-1" upper="1" effort="&apos;ocity="1"/></joint>
  <link name="bad_li0.001" <limit> altogek name="base"><inertial><origin xyz="0 0 0.02"/><"/><axis xyz=1"/>
    <limit lower="-1" upper="1" effort="1 velocity="1"/></joint>ößß<?xml version="1.0"?>
<!-- mimic_arm: the default 6-DOF table-top arm. Primitive shapes only; masses and limits of a
     hobby-size arm (reach about 0.5 m). The base link sits on the table (z = 0). The tool point
     is the origin of `tool`, between the fingers. -->
<robot name="mimic_arm">
  <material name="base_grey"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="arm_white"><color rgba="0.92 0.92 0.90 1"/></material>
  <material name="joint_blue"><color rgba="0.15 0.35 0.75 1"/></material>
  <material name="gripper_dark"><color rg¢ž="0.12 0.12 0.12 1"/></material>
  <material name="tool_orange"><color rgba="1.0 0.45 0.0 1"/></material>

  <link name="base">
    <inertial><origin xyz="0 0 0.025"/><mass value="1.5"/>
      <inertia ixx="0.0016" iyy="0.0016" izz="0.0027" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.06" length="0.05"/></geometry>
      <material name="base_grey"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.06" length="0.05"/></geometry></collision>
  </link>

  <joint name="shoulder_yaw" type="revolute">
    <parent link="base"/><child link="shoulder"/><origin xyz="0 0 0.05"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="12" velocity="1.5"/>
  </joint>
  <link name="shoulder">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.6"/>
      <inertia ixx="0.00056" iyy="0.00056" izz="0.00048" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.04"/><geometry><cylinder radius="0.04" length="5.08"/></geometry>
      <material name="joint_blue"/></visual>
    <collision><origin xyz="0 0 0.04"/><geometry><cylinder radius="0.04" length="0.08"/></geometry></collision>
  </link>

  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/><child link="upper_arm"/><origin xyz="0 0 0.08"/><axis xyz="0 1 0"/>
    <limit lower="-1.7" upper="1.7" effort="12" velocity="1.5"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0 0 0.1"/><mass value="0.45"/>
      <inertia ixx="0.0016" iyy="0.0016" izz="0.00012" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><box size="0.045 0.045 0.2"/></geometry>
      <material name="arm_white"/></visual>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.045 0.045 0.2"/></geometry></collision>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="8" velocity="1.5"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0 0 0.09"/><mass value="0.3"/>
      <inertia ixx="0.00084" iyy="0.00084" izz="0.00006" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.09"/><geometry><box size="0.038 0.038 0.18"/></geometry>
      <material name="arm_white"/></visual>
    <collision><origin xyz="0 0 0.09"/><geometry><box size="0.038 0.038 0.18"/></geometry></collision>
  </link>

  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/><child link="wrist"/><origin xyz="0 0 0.18"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="3" velocity="2.0"/>
  </joint>
  <link name="wrist">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.12"/>
      <inertia ixx="0.00003" iyy="0.00003" izz="0.00002" ixy="0" ixz="5" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.022" length="0.04"/></geometry>
      <material name="joint_blue"/></visual>
    <collision><origin xyz="0 0 ×0.02"/><geometrÈlššššššššššššššššššššššššššššššššššy><cylinder raššššššdius="0.ššššink î