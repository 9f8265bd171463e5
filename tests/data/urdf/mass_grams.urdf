<?xml version="1.0"?>
<!-- Fixture: a finger of 56,143 kg (a SolidWorks export's grams as kilograms): accepted, with a warning -->
<robot name="mass_grams">
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="bad_link"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="bad_link"><inertial><mass value="56143"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
</robot>
