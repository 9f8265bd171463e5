<?xml version="1.0"?>
<!-- Fixture: a 3 cm cube on a prismatic joint, lowered onto the table (box collision). -->
<robot name="plunger_box">
  <link name="base"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="cube"/><origin xyz="0.1 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.05" effort="20" velocity="0.2"/>
  </joint>
  <link name="cube"><inertial><origin xyz="0 0 0"/><mass value="0.2"/><inertia ixx="3e-05" iyy="3e-05" izz="3e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.03 0.03 0.03"/></geometry></visual>
    <collision><geometry><box size="0.03 0.03 0.03"/></geometry></collision>
  </link>
</robot>
