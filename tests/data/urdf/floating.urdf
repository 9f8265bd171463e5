<?xml version="1.0"?>
<!-- Fixture: a floating joint. -->
<robot name="floating">
  <link name="base"/>
  <joint name="float" type="floating"><parent link="base"/><child link="l"/></joint>
  <link name="l"><inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="6.66667e-06" iyy="6.66667e-06" izz="6.66667e-06" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
