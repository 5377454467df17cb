<?xml version="1.0"?>
<!--
  The planar two-link arm of Guechi, Blazic, Zennir and Bouzoualegh,
  "MPC Control and LQ Optimal Control of a Two-Link Robot Arm: A Comparative Study",
  Section 2 and Section 5: point masses M1 = M2 = 1 kg at the link tips,
  lengths L1 = L2 = 1 m.

  Conventions (paper, Eq. 1): angle zero = link pointing up (+z); both joints
  turn about +y, so a positive angle turns the tip toward +x and the tip is at
    x = L1 sin(q1) + L2 sin(q1 + q2),  z = L1 cos(q1) + L2 cos(q1 + q2).
  The arm moves in the vertical x-z plane; gravity acts along -z.

  Each point mass is a body whose inertial frame sits at the link tip with a
  tiny positive rotational inertia (1e-9 kg m^2), so that simulators which
  reject exactly zero inertia accept the file; M(q) then matches the closed
  form of the paper to about 1e-9.

  Effort limits of 100 N m are the paper's torque budget (Section 3.2); they are
  recorded here and applied only when saturation is asked for.
-->
<robot name="two_link">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link_blue"><color rgba="0.20 0.45 0.80 1"/></material>
  <material name="link_orange"><color rgba="0.90 0.50 0.15 1"/></material>
  <material name="mass_black"><color rgba="0.10 0.10 0.10 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="20"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="1.0"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="mass_black"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="20"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="1.0"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="mass_black"/>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="ee"/>
    <origin xyz="0 0 1" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
