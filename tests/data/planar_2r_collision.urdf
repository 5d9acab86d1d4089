<?xml version="1.0"?>
<!--
  A copy of planar_2r.urdf with its visuals as collision geometry, for the collision tests.
  The two-axis planar underactuated arm of Arai, Tanie and Shiroma (1998), Fig. 3.
  Horizontal: both joint axes are along z, gravity is along -z, so gravity acts on no joint.
  joint1 is active; joint2 is passive (effort="0": no motor, no brake).
  Link 1: length L = 0.3 m.
  Link 2: a uniform rod of length 0.3 m and mass m = 1 kg, so its centre of mass is at
  l = 0.15 m from joint2 and its inertia about the centre of mass is I = m (0.3)^2 / 12
  = 0.0075 kg m^2; then lambda = l + I / (m l) = 0.15 + 0.05 = 0.2 m, the paper's value (Eq. 29).
-->
<robot name="planar_2r_collision">
  <material name="blue"><color rgba="0.20 0.40 0.80 1.0"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1.0"/></material>
  <material name="grey"><color rgba="0.50 0.50 0.50 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
      <material name="grey"/>
    </visual><collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
      
    </collision>
  </link>

  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="100" velocity="100"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.03 0.02"/></geometry>
      <material name="blue"/>
    </visual><collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.03 0.02"/></geometry>
      
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <material name="grey"/>
    </visual><collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      
    </collision>
  </link>

  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0.025" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="0" velocity="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.025 0.02"/></geometry>
      <material name="orange"/>
    </visual><collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.025 0.02"/></geometry>
      
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.03"/></geometry>
      <material name="grey"/>
    </visual><collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.03"/></geometry>
      
    </collision>
  </link>
</robot>
