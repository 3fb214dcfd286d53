<?xml version="1.0"?>
<!--
  KUKA KR (6R) from Chiddarwar & Babu, Table 1 - the same arm as kuka_kr.dh.toml (a test checks
  that both files give the same link frames, DH frames, limits and shapes).

  Frames: joint i's <origin> is the PREVIOUS DH row, Tz(d) Tx(a) Rx(alpha) = xyz "a 0 d",
  rpy "alpha 0 0"; joint 1 sits at the identity; the fixed joint "flange" carries row 6
  (identity: Table 1 has a6 = d6 = alpha6 = 0, so the flange origin is the wrist centre).
  Every axis is z. Link frames are the URDF link frames, where the collision shapes are given;
  the DH file uses the same frames and numbers (in mm).

  Limits: Table 1 joint ranges in radians, stored [low, high] (Table 1 prints joints 2 and 3
  high to low). Velocity, acceleration and effort are ASSUMED (Table 1 gives none), plausible
  for a KR 6-class arm. `acceleration` is the URDF 1.2 attribute; this file declares no
  version (URDF 1.0), so other URDF tools ignore it; the workcell loader reads it.

  Collision shapes are sphere-swept volumes: <capsule length> is the cylinder part along the
  local z (the SSV segment), <sphere> a point SSV. <visual> mirrors <collision>.

  Masses and inertias are ASSUMED: a KR 6-class arm of 46 kg in total (base 12 kg, moving links
  34 kg); each inertia is that of a uniform solid cylinder (sphere) with the SSV's radius and
  segment length and the link's mass, about the shape's centre and axes.

  Allowed pairs (link pairs never checked for self-collision) are <disable_collisions> elements
  as in MoveIt's SRDF, placed directly under <robot>; URDF parsers ignore unknown top-level
  elements, the workcell loader reads them.
-->
<robot name="kuka_kr">
  <material name="kuka_orange"><color rgba="1.0 0.4 0.0 1.0"/></material>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.3268" ixy="0" ixz="0" iyy="0.3268" iyz="0" izz="0.1536"/>
    </inertial>
    <visual name="base_column">
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><capsule radius="0.16" length="0.5"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="base_column">
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><capsule radius="0.16" length="0.5"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.14 0 0.715" rpy="0 1.5707963267948966 0"/>
      <mass value="11"/>
      <inertia ixx="0.125767" ixy="0" ixz="0" iyy="0.125767" iyz="0" izz="0.1078"/>
    </inertial>
    <visual name="link1_shoulder">
      <origin xyz="0.14 0 0.715" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.14" length="0.28"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="link1_shoulder">
      <origin xyz="0.14 0 0.715" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.14" length="0.28"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.3075 0 0" rpy="0 1.5707963267948966 0"/>
      <mass value="10"/>
      <inertia ixx="0.351187" ixy="0" ixz="0" iyy="0.351187" iyz="0" izz="0.072"/>
    </inertial>
    <visual name="link2_upper_arm">
      <origin xyz="0.3075 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.12" length="0.615"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="link2_upper_arm">
      <origin xyz="0.3075 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.12" length="0.615"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 -0.125 0" rpy="1.5707963267948966 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.0411667" ixy="0" ixz="0" iyy="0.0411667" iyz="0" izz="0.03025"/>
    </inertial>
    <visual name="link3_elbow">
      <origin xyz="0 -0.125 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.11" length="0.25"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="link3_elbow">
      <origin xyz="0 -0.125 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.11" length="0.25"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.395" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.0451667" ixy="0" ixz="0" iyy="0.0451667" iyz="0" izz="0.02025"/>
    </inertial>
    <visual name="link4_forearm">
      <origin xyz="0 0 0.395" rpy="0 0 0"/>
      <geometry><capsule radius="0.09" length="0.29"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="link4_forearm">
      <origin xyz="0 0 0.395" rpy="0 0 0"/>
      <geometry><capsule radius="0.09" length="0.29"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual name="link5_wrist">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="link5_wrist">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00072" ixy="0" ixz="0" iyy="0.00072" iyz="0" izz="0.00072"/>
    </inertial>
    <visual name="link6_tool">
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="link6_tool">
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <link name="flange"/>
  <joint name="a1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="2.6179938779914944" effort="300" velocity="2.722713633111154" acceleration="6.806784082777885"/>
  </joint>
  <joint name="a2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.28 0 0.715" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9599310885968813" upper="-0.5235987755982988" effort="300" velocity="2.722713633111154" acceleration="6.806784082777885"/>
  </joint>
  <joint name="a3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.615 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.6651914291880923" upper="-1.0471975511965976" effort="150" velocity="2.722713633111154" acceleration="6.806784082777885"/>
  </joint>
  <joint name="a4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.71238898038469" upper="1.5707963267948966" effort="30" velocity="5.98647933434055" acceleration="15.009831567151235"/>
  </joint>
  <joint name="a5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.54" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.235987755982989" upper="0.9424777960769379" effort="30" velocity="6.318091892219473" acceleration="15.707963267948966"/>
  </joint>
  <joint name="a6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="5.410520681182422" effort="20" velocity="11.501719770642632" acceleration="28.797932657906436"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="link6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <disable_collisions link1="base" link2="link2" reason="never within limits: with joint 2 in [-55, -30] deg the upper arm leaves the shoulder downwards and outwards; the closest approach to the base column is at axis 2, about 70 mm clear"/>
  <disable_collisions link1="link1" link2="link3" reason="never within limits: the elbow stays at least 615 mm from axis 2, the elbow housing reaches 250 mm back; over 100 mm clear of the carousel"/>
</robot>
