<?xml version="1.0"?>
<!-- Fixture: one joint of each type, a mesh collider (relative path) and a package:// mesh. -->
<robot name="all_joints">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.1 0.1 0.04"/></geometry></collision>
  </link>
  <joint name="yaw" type="revolute">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0.04"/><axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="5" velocity="1.0"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.3"/><inertia ixx="0.0003" iyy="0.0003" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/wedge.obj"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>
  </link>
  <joint name="spin" type="continuous">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit effort="2" velocity="2.0"/>
  </joint>
  <link name="l2">
    <inertial><mass value="0.2"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><mesh filename="meshes/wedge.stl"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="l2"/><child link="l3"/><origin xyz="0 0 0.05"/><axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.05" effort="20" velocity="0.2"/>
  </joint>
  <link name="l3">
    <inertial><mass value="0.1"/><inertia ixx="0.00005" iyy="0.00005" izz="0.00005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://fixture_pkg/meshes/wedge.stl" scale="2 2 2"/></geometry></visual>
    <collision><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="l3"/><child link="tip"/><origin xyz="0.02 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
