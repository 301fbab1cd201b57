<?xml version="1.0"?>
<robot name="rover">
  <link name="chassis">
    <visual><origin xyz="0 0 0.08"/><geometry><box size="0.40 0.30 0.10"/></geometry></visual>
  </link>
  <link name="lidar">
    <visual><geometry><cylinder radius="0.03" length="0.04"/></geometry></visual>
  </link>
  <joint name="lidar_mount" type="fixed">
    <parent link="chassis"/><child link="lidar"/><origin xyz="0.15 0 0.12"/>
  </joint>
  <link name="wheel_left">
    <visual><geometry><cylinder radius="0.05" length="0.03"/></geometry></visual>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="chassis"/><child link="wheel_left"/><origin xyz="0 0.16 0.05"/><axis xyz="0 1 0"/>
  </joint>
  <link name="arm_root">
    <visual><geometry><box size="0.06 0.06 0.04"/></geometry></visual>
  </link>
  <joint name="arm_root_mount" type="fixed">
    <parent link="chassis"/><child link="arm_root"/><origin xyz="0.10 0 0.13"/>
  </joint>
</robot>
