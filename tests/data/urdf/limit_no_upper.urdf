<?xml version="1.0"?>
<!-- Fixture: a revolute joint whose <limit> leaves out upper. -->
<robot name="limit_no_upper">
  <link name="base"/>
  <joint name="swing" type="revolute"><parent link="base"/><child link="l"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" effort="1" velocity="1"/></joint>
  <link name="l"><inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="6.66667e-06" iyy="6.66667e-06" izz="6.66667e-06" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
