<?xml version="1.0"?>
<!-- A two-link arm for the model-file loader's tests: oblique joint origins and axes, a box,
     a capsule (along its local z) and a sphere. -->
<robot name="two_link">
  <link name="base">
    <collision name="base_box">
      <origin xyz="0 0 0.05" rpy="0 0 0.1"/>
      <geometry><box size="0.2 0.15 0.1"/></geometry>
    </collision>
  </link>
  <link name="upper">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="0.3"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-4"/>
    </inertial>
    <collision name="upper_capsule">
      <origin xyz="0 0 0.15" rpy="0.2 0 0"/>
      <geometry><capsule radius="0.03" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="lower">
    <collision name="tip">
      <origin xyz="0.02 0 0.2"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0.3 0.2"/>
    <parent link="base"/>
    <child link="upper"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <origin xyz="0 0 0.3" rpy="0.1 0 -0.4"/>
    <parent link="upper"/>
    <child link="lower"/>
    <axis xyz="1 1 0"/>
    <limit lower="0" upper="2.0" effort="1" velocity="1"/>
  </joint>
</robot>
