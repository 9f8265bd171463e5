<?xml version="1.0"?>
<!-- Fixture: a xacro file, not expanded. -->
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="len" value="0.3"/>
  <link name="base"/>
</robot>
