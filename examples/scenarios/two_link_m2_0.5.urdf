<?xml version='1.0' encoding='utf-8'?>
<!-- Two-link arm (Guechi et al., Section 2) written by twolink-pin: point masses m1 = 1.0 kg, m2 = 0.5 kg at the tips, l1 = 1.0 m, l2 = 1.0 m; angle zero = link up (+z), joints about +y; effort limits 100.0 N m (applied only when saturation is asked for). -->
<robot name="two_link_m2_0.5">
  <link name="base_link">
    <visual>
      <geometry>
        <cylinder radius="0.06" length="0.12"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 -0.0 0.0"/>
      <material name="base_grey"/>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-09" ixy="0.0" ixz="0.0" iyy="1e-09" iyz="0.0" izz="1e-09"/>
    </inertial>
    <visual>
      <geometry>
        <cylinder radius="0.025" length="1.0"/>
      </geometry>
      <origin xyz="0.0 0.0 0.5" rpy="0.0 -0.0 0.0"/>
      <material name="link_blue"/>
    </visual>
    <visual>
      <geometry>
        <sphere radius="0.07"/>
      </geometry>
      <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
      <material name="mass_black"/>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.5"/>
      <inertia ixx="1e-09" ixy="0.0" ixz="0.0" iyy="1e-09" iyz="0.0" izz="1e-09"/>
    </inertial>
    <visual>
      <geometry>
        <cylinder radius="0.025" length="1.0"/>
      </geometry>
      <origin xyz="0.0 0.0 0.5" rpy="0.0 -0.0 0.0"/>
      <material name="link_orange"/>
    </visual>
    <visual>
      <geometry>
        <sphere radius="0.07"/>
      </geometry>
      <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
      <material name="mass_black"/>
    </visual>
  </link>
  <link name="ee"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="100.0" velocity="20.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="100.0" velocity="20.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="ee"/>
    <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <material name="base_grey">
    <color rgba="0.35 0.35 0.38 1.0"/>
  </material>
  <material name="link_blue">
    <color rgba="0.2 0.45 0.8 1.0"/>
  </material>
  <material name="link_orange">
    <color rgba="0.9 0.5 0.15 1.0"/>
  </material>
  <material name="mass_black">
    <color rgba="0.1 0.1 0.1 1.0"/>
  </material>
</robot>
