<?xml version="1.0"?>
<!--
  A three-joint planar arm for bmc's tests (illustrative values). The joints turn about y and the
  links lie along x, so the arm moves in the vertical x-z plane and gravity (-9.81 m/s² along z,
  Pinocchio's default) acts on every joint. Centres of mass sit off the link axes and the inertia
  tensors have products of inertia, so no parameter vanishes by symmetry. A fixed tool at the tip
  is merged into link 3 by the parser.
-->
<robot name="planar3">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.18 0.01 0.02" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.010" ixy="0.001" ixz="0.002" iyy="0.060" iyz="0.0005" izz="0.058"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 -0.01 0.015" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.006" ixy="-0.0008" ixz="0.001" iyy="0.030" iyz="0.0003" izz="0.029"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.10 0.005 -0.01" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.002" ixy="0.0002" ixz="-0.0004" iyy="0.008" iyz="0.0001" izz="0.0075"/>
    </inertial>
  </link>
  <link name="tool">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="5"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.40 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="60" velocity="5"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="30" velocity="5"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>
</robot>
