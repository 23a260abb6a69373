<?xml version="1.0"?>
<!--
  nonholo_pin car-like (tricycle) test platform.
  Base frame origin: rear-axle midpoint (x forward, y left, z up). Ground plane: z = -0.10 m.
  Chassis 10 kg; two driven rear wheels r = 0.10 m at y = +-0.22 m (left spin axis +y, right -y);
  one steered front wheel r = 0.10 m on the centre line, wheelbase L = 0.50 m. The steering axis is
  vertical through the front wheel's centre, so every rolling constraint is consistent (tricycle).
  The steering joint is actuated (2 N m, 3 rad/s); the front wheel's spin is passive. Rear motors are
  limited to 3 N m and 30 rad/s.
  Inertias are those of the solid primitives drawn.
-->
<robot name="carlike">
  <material name="chassis_red"><color rgba="0.75 0.20 0.15 1.0"/></material>
  <material name="tyre_black"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="fork_grey"><color rgba="0.55 0.55 0.55 1.0"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0.25 0 0.06" rpy="0 0 0"/>
      <mass value="10.0"/>
      <!-- solid box 0.70 x 0.30 x 0.10 m -->
      <inertia ixx="0.08333333333333333" ixy="0" ixz="0" iyy="0.4166666666666667" iyz="0" izz="0.4833333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.70 0.30 0.10"/></geometry>
      <material name="chassis_red"/>
    </visual>
    <collision>
      <origin xyz="0.25 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.70 0.30 0.10"/></geometry>
    </collision>
  </link>

  <!-- solid cylinder r = 0.10 m, width 0.04 m, 1 kg -->
  <link name="wheel_left_link">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.0026333333333333334" ixy="0" ixz="0" iyy="0.0026333333333333334" iyz="0" izz="0.005"/>
    </inertial>
    <visual><geometry><cylinder radius="0.10" length="0.04"/></geometry><material name="tyre_black"/></visual>
    <collision><geometry><cylinder radius="0.10" length="0.04"/></geometry></collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.22 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>

  <link name="wheel_right_link">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.0026333333333333334" ixy="0" ixz="0" iyy="0.0026333333333333334" iyz="0" izz="0.005"/>
    </inertial>
    <visual><geometry><cylinder radius="0.10" length="0.04"/></geometry><material name="tyre_black"/></visual>
    <collision><geometry><cylinder radius="0.10" length="0.04"/></geometry></collision>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.22 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>

  <!-- steering fork: solid cylinder r = 0.02 m, height 0.08 m, 0.2 kg, centred on the steering axis -->
  <link name="steering_link">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.00012666666666666666" ixy="0" ixz="0" iyy="0.00012666666666666666" iyz="0" izz="0.00004"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.08"/></geometry>
      <material name="fork_grey"/>
    </visual>
  </link>
  <joint name="steering_joint" type="revolute">
    <parent link="base_link"/>
    <child link="steering_link"/>
    <origin xyz="0.50 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="2.0" velocity="3.0"/>
  </joint>

  <!-- front wheel: solid cylinder r = 0.10 m, width 0.04 m, 0.8 kg -->
  <link name="front_wheel_link">
    <inertial>
      <mass value="0.8"/>
      <inertia ixx="0.0021066666666666666" ixy="0" ixz="0" iyy="0.0021066666666666666" iyz="0" izz="0.004"/>
    </inertial>
    <visual><geometry><cylinder radius="0.10" length="0.04"/></geometry><material name="tyre_black"/></visual>
    <collision><geometry><cylinder radius="0.10" length="0.04"/></geometry></collision>
  </link>
  <joint name="front_wheel_joint" type="continuous">
    <parent link="steering_link"/>
    <child link="front_wheel_link"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="20.0" velocity="30.0"/>
  </joint>
</robot>
