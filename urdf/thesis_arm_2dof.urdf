<?xml version="1.0"?>
<!--
  Thesis 2-DOF arm, Table 4.2 and Fig. 4.1. Two revolute joints about b2 (FRD y),
  i.e. about -y in FLU, so the URDF joint angles equal the thesis alpha and
  positive alpha swings the link towards +x (forward). alpha = 0 hangs straight
  down. Links: 0.1 kg each, 0.2 m and 0.3 m, COM at mid-link.
  Inertias as printed in Table 4.2, about each link's COM in a frame whose z runs
  along the link: [7.508, 7.533, 0.0417] x 1e-4 kg m^2 for BOTH links. For the
  0.2 m link a slender rod would give m l^2 / 12 = 3.33e-4; the printed value is
  that of the 0.3 m link (docs/thesis-errata.md). We keep the printed values.
  The root link arm_mount is massless; the composer attaches it to the vehicle
  with the mount placement (default 0.05 m below the centre).
-->
<robot name="thesis_arm_2dof">
  <material name="link1"><color rgba="0.8 0.2 0.2 1"/></material>
  <material name="link2"><color rgba="0.9 0.7 0.1 1"/></material>
  <link name="arm_mount"/>
  <link name="arm_link1">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="7.508e-4" ixy="0" ixz="0" iyy="7.533e-4" iyz="0" izz="0.0417e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.2"/></geometry>
      <material name="link1"/>
    </visual>
  </link>
  <link name="arm_link2">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="7.508e-4" ixy="0" ixz="0" iyy="7.533e-4" iyz="0" izz="0.0417e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.3"/></geometry>
      <material name="link2"/>
    </visual>
  </link>
  <link name="end_effector"/>
  <joint name="arm_joint1" type="revolute">
    <parent link="arm_mount"/>
    <child link="arm_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="5" velocity="10"/>
  </joint>
  <joint name="arm_joint2" type="continuous">
    <parent link="arm_link1"/>
    <child link="arm_link2"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="5" velocity="20"/>
  </joint>
  <joint name="end_effector_joint" type="fixed">
    <parent link="arm_link2"/>
    <child link="end_effector"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
  </joint>
</robot>
