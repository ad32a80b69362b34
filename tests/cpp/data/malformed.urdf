<?xml version="1.0"?>
<robot name="malformed">
  <link name="a">
    <inertial><mass value="1.0"/>
  </link>
</robot
