<?xml version="1.0"?>
<robot name="malformed">
  <link name="base">
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry>
  </link>
</robot>
