<?xml version="1.0"?>
<!-- Fixture: a vertical plunger on a prismatic joint, standing over the button at x = 0.25. -->
<robot name="pusher">
  <link name="base"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="plunger"/><origin xyz="0.25 0 0.12"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.1" effort="50" velocity="0.1"/>
  </joint>
  <link name="plunger">
    <inertial><mass value="0.2"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><cylinder radius="0.015" length="0.06"/></geometry></visual>
    <collision><geometry><cylinder radius="0.015" length="0.06"/></geometry></collision>
  </link>
</robot>
