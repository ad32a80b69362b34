<?xml version="1.0"?>
<robot name="floating_joint">
  <link name="base"><inertial><mass value="1.0"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="free_body"><inertial><mass value="1.0"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="free_flyer_joint" type="floating">
    <parent link="base"/>
    <child link="free_body"/>
  </joint>
</robot>
