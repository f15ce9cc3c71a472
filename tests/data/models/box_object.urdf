<?xml version="1.0"?>
<!-- A box object whose centre of mass is off the link origin, with a rotated inertia frame. -->
<robot name="box_object">
  <link name="crate">
    <inertial>
      <origin xyz="0.01 0.02 0" rpy="0 0 1.5707963267948966"/>
      <mass value="0.5"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="2e-3" iyz="0" izz="3e-3"/>
    </inertial>
    <collision name="shell">
      <origin xyz="0 0 0"/>
      <geometry><box size="0.1 0.08 0.06"/></geometry>
    </collision>
  </link>
</robot>
