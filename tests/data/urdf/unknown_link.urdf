<?xml version="1.0"?>
<robot name="unknown_link">
  <link name="base"/>
  <joint name="j1" type="fixed"><parent link="base"/><child link="ghost"/></joint>
</robot>
