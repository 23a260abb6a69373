<?xml version="1.0"?>
<!--
  nonholo_pin differential-drive test platform.
  Base frame origin: axle midpoint (x forward, y left, z up). Ground plane: z = -0.10 m.
  Chassis 12 kg, centre of mass 5 cm ahead of the axle at axle height; front ball caster 0.5 kg on a
  fixed joint 20 cm ahead of the axle (it carries load, adds no rolling constraint), so the centre of
  mass (4.83 cm ahead) lies inside the support triangle of the two wheel contacts and the caster;
  two driven wheels r = 0.10 m at y = +-0.20 m, motors limited to 3 N m and 30 rad/s.
  The wheel frames are rotated opposite ways (left spin axis +y, right spin axis -y) on purpose.
  Inertias are those of the solid primitives drawn (box, sphere, cylinders).
-->
<robot name="diffdrive">
  <material name="chassis_blue"><color rgba="0.20 0.35 0.70 1.0"/></material>
  <material name="tyre_black"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="caster_grey"><color rgba="0.60 0.60 0.60 1.0"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0.05 0 0.0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <!-- solid box 0.40 x 0.32 x 0.12 m -->
      <inertia ixx="0.1168" ixy="0" ixz="0" iyy="0.1744" iyz="0" izz="0.2624"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.32 0.12"/></geometry>
      <material name="chassis_blue"/>
    </visual>
    <collision>
      <origin xyz="0.05 0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.32 0.12"/></geometry>
    </collision>
  </link>

  <link name="caster_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <!-- solid sphere r = 0.05 m -->
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="caster_grey"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_link"/>
    <origin xyz="0.20 0 -0.05" rpy="0 0 0"/>
  </joint>

  <!-- solid cylinder r = 0.10 m, width 0.04 m, 1 kg: I_axis = m r^2 / 2, I_perp = m (3 r^2 + h^2) / 12 -->
  <link name="wheel_left_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0026333333333333334" ixy="0" ixz="0" iyy="0.0026333333333333334" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
      <material name="tyre_black"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.20 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>

  <link name="wheel_right_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0026333333333333334" ixy="0" ixz="0" iyy="0.0026333333333333334" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
      <material name="tyre_black"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.20 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>
</robot>
