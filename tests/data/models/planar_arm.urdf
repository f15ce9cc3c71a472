<?xml version="1.0"?>
<!-- A planar two-link arm (links 0.3 m and 0.2 m, joints about z) with a fixed fingertip link;
     the elbow is continuous (limits come from the task's `continuous_limits`). -->
<robot name="planar_arm">
  <link name="arm_base">
    <collision name="base">
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <link name="arm_link1">
    <collision name="body">
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.02" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="arm_link2">
    <collision name="body">
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.02" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="arm_tip">
    <collision name="pad">
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
    <visual>
      <geometry><mesh filename="package://nowhere/tip.obj"/></geometry>
    </visual>
  </link>
  <joint name="arm_j1" type="revolute">
    <parent link="arm_base"/>
    <child link="arm_link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="1" velocity="1"/>
  </joint>
  <joint name="arm_j2" type="continuous">
    <origin xyz="0.3 0 0"/>
    <parent link="arm_link1"/>
    <child link="arm_link2"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="arm_tip_weld" type="fixed">
    <origin xyz="0.2 0 0"/>
    <parent link="arm_link2"/>
    <child link="arm_tip"/>
  </joint>
</robot>
