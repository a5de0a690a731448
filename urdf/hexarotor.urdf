<?xml version="1.0"?>
<!--
  A heavy-lift hexarotor that carries the Unitree Z1 arm (about 5.2 kg), which the
  thesis quadrotor cannot lift (hovering with Z1 would need 178 % of its thrust).
  Not from the thesis: an illustrative 4.2 kg airframe of the class of industrial
  hexarotors with 16-inch propellers. m = 4.2 kg, J = diag(0.16, 0.16, 0.30) kg m^2
  (a 0.3 m central body with six 0.5 m arms, motors at the tips).
  Frames: base_link is the vehicle body frame in FLU (x forward, y left, z up) at
  the geometric centre, which is also the COM. The six rotors sit on a 0.5 m
  radius in "x" layout: rotor_i at 30 + 60 (i - 1) degrees counter-clockwise from
  b1 seen from above, spinning cw, ccw, cw, ... Thrust acts along +z of each rotor
  frame (-b3 in FRD). Coefficients, spin and f_max: see the .toml sidecar.
-->
<robot name="hexarotor">
  <material name="frame"><color rgba="0.25 0.25 0.3 1"/></material>
  <material name="prop_cw"><color rgba="0.1 0.5 0.9 0.6"/></material>
  <material name="prop_ccw"><color rgba="0.9 0.4 0.1 0.6"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.2"/>
      <inertia ixx="0.16" ixy="0" ixz="0" iyy="0.16" iyz="0" izz="0.30"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.30 0.30 0.08"/></geometry>
      <material name="frame"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0.523598775598"/>
      <geometry><box size="1.000 0.03 0.03"/></geometry>
      <material name="frame"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 1.570796326795"/>
      <geometry><box size="1.000 0.03 0.03"/></geometry>
      <material name="frame"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 2.617993877991"/>
      <geometry><box size="1.000 0.03 0.03"/></geometry>
      <material name="frame"/>
    </visual>
  </link>
  <link name="rotor_1">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.005"/></geometry>
      <material name="prop_cw"/>
    </visual>
  </link>
  <joint name="rotor_1_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_1"/>
    <origin xyz="0.433012701892 0.250000000000 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor_2">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.005"/></geometry>
      <material name="prop_ccw"/>
    </visual>
  </link>
  <joint name="rotor_2_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_2"/>
    <origin xyz="0.000000000000 0.500000000000 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor_3">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.005"/></geometry>
      <material name="prop_cw"/>
    </visual>
  </link>
  <joint name="rotor_3_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_3"/>
    <origin xyz="-0.433012701892 0.250000000000 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor_4">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.005"/></geometry>
      <material name="prop_ccw"/>
    </visual>
  </link>
  <joint name="rotor_4_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_4"/>
    <origin xyz="-0.433012701892 -0.250000000000 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor_5">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.005"/></geometry>
      <material name="prop_cw"/>
    </visual>
  </link>
  <joint name="rotor_5_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_5"/>
    <origin xyz="-0.000000000000 -0.500000000000 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor_6">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.005"/></geometry>
      <material name="prop_ccw"/>
    </visual>
  </link>
  <joint name="rotor_6_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rotor_6"/>
    <origin xyz="0.433012701892 -0.250000000000 0" rpy="0 0 0"/>
  </joint>
</robot>
