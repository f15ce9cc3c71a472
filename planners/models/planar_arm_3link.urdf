<?xml version="1.0"?>
<!-- A planar arm with three revolute joints about +z, for contactplan's planar bimanual task
     (planners/planar_bimanual.toml). Written for contactplan; the proportions follow the
     three joints of a KUKA iiwa that move in a horizontal plane in Pang et al.'s planar
     bimanual task (joints 2, 4, 6): upper arm 0.42 m, forearm 0.40 m, hand 0.16 m to the
     centre of a 0.05 m spherical end effector.

     Collision geometry: spheres of radius 0.045 to 0.06 m along each link, 0.08 to 0.11 m apart (planar tasks
     see them as disks); the links run along +x at q = 0. The base is the root link; the task
     welds it to the world. Masses and inertias are nominal: the quasi-dynamic model treats
     robots as position-controlled and ignores them. Joint limits are those of the iiwa's
     joints 2, 4 and 6: +-120 degrees. -->
<robot name="planar_arm_3link">
  <link name="base">
    <inertial><mass value="4.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision name="base"><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="upper_arm">
    <inertial><origin xyz="0.21 0 0"/><mass value="4.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/></inertial>
    <collision name="s1"><origin xyz="0.11 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision name="s2"><origin xyz="0.21 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision name="s3"><origin xyz="0.31 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <link name="forearm">
    <inertial><origin xyz="0.2 0 0"/><mass value="3.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial>
    <collision name="elbow"><geometry><sphere radius="0.05"/></geometry></collision>
    <collision name="s1"><origin xyz="0.1 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision name="s2"><origin xyz="0.2 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision name="s3"><origin xyz="0.3 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <link name="hand">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.0"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>
    <collision name="wrist"><geometry><sphere radius="0.045"/></geometry></collision>
    <collision name="palm"><origin xyz="0.08 0 0"/><geometry><sphere radius="0.045"/></geometry></collision>
    <collision name="tip"><origin xyz="0.16 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="upper_arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="176" velocity="1.71"/>
  </joint>
  <joint name="j2" type="revolute">
    <origin xyz="0.42 0 0"/>
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="110" velocity="2.27"/>
  </joint>
  <joint name="j3" type="revolute">
    <origin xyz="0.40 0 0"/>
    <parent link="forearm"/>
    <child link="hand"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="40" velocity="3.14"/>
  </joint>
</robot>
