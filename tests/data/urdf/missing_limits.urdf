<?xml version="1.0"?>
<robot name="missing_limits">
  <link name="base"/>
  <joint name="elbow" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  <link name="l1"/>
</robot>
