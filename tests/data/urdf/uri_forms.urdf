<?xml version="1.0"?>
<!-- Fixture: a percent-encoded mesh path and a model:// URI (looked up as package:// is). -->
<robot name="uri_forms">
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="l"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l"><inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="1.5e-05" iyy="1.5e-05" izz="1.5e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/cube%2030.stl"/></geometry></visual>
    <collision><geometry><mesh filename="model://ur5_fixture_description/meshes/visual/shoulder_link.stl"/></geometry></collision></link>
</robot>
