<?xml version="1.0"?>
<!-- Fixture: expanded by hand, with one ${...} left in a visual origin. -->
<robot name="xacro_leftover" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="l"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l"><inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="6.66667e-06" iyy="6.66667e-06" izz="6.66667e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 ${pi/2}"/><geometry><box size="0.02 0.02 0.02"/></geometry></visual>
    <collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
</robot>
