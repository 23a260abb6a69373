<?xml version="1.0"?>
<!--
  nonholo_pin test robot for the MuJoCo plant: a differential drive on three supports that differs
  from the shipped diffdrive wherever a mapping could hide an error.
  Base frame origin 5 cm above the axle (x forward, y left, z up); ground plane z = -0.125 m.
  Chassis 12 kg, centre of mass BEHIND the axle, off the centre line and 2 cm above the axle,
  (-0.05, 0.01, -0.03) m, with products of inertia (ixy, ixz, iyz nonzero; positive definite, triangle
  inequality met); ball caster 0.3 kg, r = 0.04 m, on a fixed joint 30 cm behind the axle (the robot's
  centre of mass, about 5 cm behind the axle, lies inside the support triangle);
  two driven wheels r = 0.075 m, width 0.03 m, 0.8 kg, at y = +-0.18 m, motors limited to 1.5 N m
  (20 N of traction per wheel against about 56 N of load: a full-torque start neither slips at
  mu = 1 nor lifts a wheel):
  the left wheel's frame is rotated (rpy = pi/2 0 0) and spins about its local -z, the right one's is
  not rotated and spins about its local +y (its cylinder is turned onto that axis).
  Wheel inertias are those of the solid cylinders (I_axis = m r^2 / 2, I_perp = m (3 r^2 + w^2) / 12).
-->
<robot name="three_support">
  <link name="chassis">
    <inertial>
      <origin xyz="-0.05 0.01 -0.03" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.10" ixy="0.005" ixz="-0.008" iyy="0.17" iyz="0.003" izz="0.25"/>
    </inertial>
    <collision>
      <origin xyz="-0.05 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.30 0.10"/></geometry>
    </collision>
  </link>

  <link name="caster_ball">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000192" ixy="0" ixz="0" iyy="0.000192" iyz="0" izz="0.000192"/>
    </inertial>
    <collision>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="caster_mount" type="fixed">
    <parent link="chassis"/>
    <child link="caster_ball"/>
    <origin xyz="-0.30 0 -0.085" rpy="0 0 0"/>
  </joint>

  <link name="left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001185" ixy="0" ixz="0" iyy="0.001185" iyz="0" izz="0.00225"/>
    </inertial>
    <collision>
      <geometry><cylinder radius="0.075" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.18 -0.05" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="1.5" velocity="40.0"/>
  </joint>

  <link name="right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001185" ixy="0" ixz="0" iyy="0.00225" iyz="0" izz="0.001185"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.18 -0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="1.5" velocity="40.0"/>
  </joint>
</robot>
