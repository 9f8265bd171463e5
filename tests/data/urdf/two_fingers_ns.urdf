<?xml version="1.0"?>
<!-- Fixture: an arm whose hand carries two fingers, and a tcp frame. -->
<robot name="two_fingers_ns">
  <link name="base"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.05"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <link name="arm"><inertial><origin xyz="0 0 0.15"/><mass value="0.5"/><inertia ixx="0.00381667" iyy="0.00381667" izz="0.000133333" ixy="0" ixz="0" iyz="0"/></inertial><collision><origin xyz="0 0 0.15"/><geometry><box size="0.04 0.04 0.3"/></geometry></collision></link>
  <joint name="wrist" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0 0 0.3"/></joint>
  <link name="hand"><inertial><origin xyz="0 0 0"/><mass value="0.2"/><inertia ixx="1.33333e-05" iyy="6.66667e-05" izz="6.66667e-05" ixy="0" ixz="0" iyz="0"/></inertial><collision><origin xyz="0 0 0"/><geometry><box size="0.06 0.02 0.02"/></geometry></collision></link>
  <joint name="finger_a" type="prismatic"><parent link="hand"/><child link="finger_left"/><origin xyz="0.02 0 0.03"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.02" effort="5" velocity="0.1"/></joint>
  <link name="finger_left"><inertial><origin xyz="0 0 0"/><mass value="0.02"/><inertia ixx="1.66667e-06" iyy="1.66667e-06" izz="3.33333e-07" ixy="0" ixz="0" iyz="0"/></inertial><collision><origin xyz="0 0 0"/><geometry><box size="0.01 0.01 0.03"/></geometry></collision></link>
  <joint name="finger_b" type="prismatic"><parent link="hand"/><child link="finger_right"/><origin xyz="-0.02 0 0.03"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.02" effort="5" velocity="0.1"/></joint>
  <link name="finger_right"><inertial><origin xyz="0 0 0"/><mass value="0.02"/><inertia ixx="1.66667e-06" iyy="1.66667e-06" izz="3.33333e-07" ixy="0" ixz="0" iyz="0"/></inertial><collision><origin xyz="0 0 0"/><geometry><box size="0.01 0.01 0.03"/></geometry></collision></link>
  <joint name="tool0_joint" type="fixed"><parent link="hand"/><child link="ur5e/tool0"/><origin xyz="0 0 0.04"/></joint>
  <link name="ur5e/tool0"/>
  <gazebo><plugin filename="libgazebo_ros2_control.so" name="gazebo_ros2_control"><parameters>$(find ur_description)/config/controllers.yaml</parameters></plugin></gazebo>
</robot>
