<?xml version="1.0"?>
<!--
  A 7-DOF test arm written for the kinematics tests (not a real robot). It exercises what the
  built-in arm does not: joint origins with rpy rotations, a skewed (non-unit-axis) joint axis,
  a negative axis, a continuous joint, fixed joints between moving joints and after the last,
  and a link with no collision geometry. Tip link "tool".
-->
<robot name="arm7">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base"/>
    <origin xyz="0.1 -0.05 0.3" rpy="0 0 0.4"/>
  </joint>
  <link name="base">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.08" length="0.2"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="1.5" effort="100"/>
  </joint>
  <link name="l1">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.06" length="0.2"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2" rpy="1.5707963 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" velocity="1.5" effort="100"/>
  </joint>
  <link name="l2">
    <collision><origin xyz="0 0.15 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
  </link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0 0.3 0" rpy="-1.5707963 0 0.2"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.9" upper="2.9" velocity="1.5" effort="60"/>
  </joint>
  <link name="l3">
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.08 0.08 0.2"/></geometry></collision>
  </link>
  <joint name="j4" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.02 0 0.2" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.2" upper="2.2" velocity="1.5" effort="60"/>
  </joint>
  <link name="l4">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.045" length="0.2"/></geometry></collision>
  </link>
  <joint name="l4_extension" type="fixed">
    <parent link="l4"/><child link="l4b"/>
    <origin xyz="0 0 0.2" rpy="0 0.25 0"/>
  </joint>
  <link name="l4b">
    <collision><origin xyz="0 0 0.05"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <joint name="j5" type="revolute">
    <parent link="l4b"/><child link="l5"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.9" upper="2.9" velocity="2.0" effort="30"/>
  </joint>
  <link name="l5"/>
  <joint name="j6" type="revolute">
    <parent link="l5"/><child link="l6"/>
    <origin xyz="0 0 0.15" rpy="0 0 -0.5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="2.0" effort="30"/>
  </joint>
  <link name="l6">
    <collision><origin xyz="0 0 0.04"/><geometry><box size="0.06 0.06 0.08"/></geometry></collision>
  </link>
  <joint name="j7" type="continuous">
    <parent link="l6"/><child link="l7"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit velocity="3.0" effort="10"/>
  </joint>
  <link name="l7">
    <collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.04" length="0.04"/></geometry></collision>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="l7"/><child link="tool"/>
    <origin xyz="0 0.01 0.12" rpy="0 -1.5707963 0"/>
  </joint>
  <link name="tool"/>
</robot>
