<?xml version="1.0"?>
<!-- dshumanoid test model: base + fixed tip, then a revolute, a prismatic and a continuous
     joint in a chain. Values chosen so that the CoM can be computed by hand. -->
<robot name="test_chain">
  <link name="base">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.05"/></geometry>
    </collision>
  </link>
  <joint name="base_to_tip" type="fixed">
    <parent link="base"/>
    <child link="base_tip"/>
    <origin xyz="0 0 0.2" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="base_tip">
    <inertial>
      <origin xyz="0 0.1 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="2.0" effort="10.0" velocity="3.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/>
    </inertial>
    <collision>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/dummy_mesh.stl" scale="0.5 0.5 0.5"/></geometry>
    </collision>
    <visual>
      <geometry><mesh filename="dummy_mesh.stl"/></geometry>
    </visual>
  </link>
  <joint name="j2" type="prismatic">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.25" effort="50.0" velocity="0.5"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.007" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.009"/>
    </inertial>
    <collision>
      <geometry><cylinder radius="0.03" length="0.2"/></geometry>
    </collision>
    <collision>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="j3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="5.0" velocity="4.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
</robot>
