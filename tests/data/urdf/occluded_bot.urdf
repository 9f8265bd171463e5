<?xml version="1.0"?>
<!-- Fixture: sphere_bot.urdf with a wall (a visual of the base) between the orange sphere and
     the default camera: the sphere must be reported hidden. -->
<robot name="sphere_bot">
  <link name="base">
    <visual><origin xyz="0.45 0 0.3"/><geometry><box size="0.02 0.5 0.5"/></geometry></visual>
  </link>
  <joint name="x" type="prismatic"><parent link="base"/><child link="lx"/><origin xyz="0.2 0 0.15"/><axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="50" velocity="0.2"/></joint>
  <link name="lx"><inertial><mass value="0.1"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="y" type="prismatic"><parent link="lx"/><child link="ly"/><axis xyz="0 1 0"/>
    <limit lower="-0.3" upper="0.3" effort="50" velocity="0.2"/></joint>
  <link name="ly"><inertial><mass value="0.1"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="z" type="prismatic"><parent link="ly"/><child link="ball"/><axis xyz="0 0 1"/>
    <limit lower="-0.3" upper="0.3" effort="50" velocity="0.2"/></joint>
  <link name="ball">
    <inertial><mass value="0.1"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="0.015"/></geometry><material name="o"><color rgba="1 0.5 0 1"/></material></visual>
  </link>
</robot>
