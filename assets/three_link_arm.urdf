<?xml version="1.0"?>
<!--
  Three-joint spatial arm with primitive geometry, shipped with arm_clac so that the tests
  and experiments/compare_three_link.toml cover an arm other than the paper's (nq = nv = 3,
  non-planar, effort and velocity limits, joint damping, no meshes).

  base_yaw turns the column about the vertical z axis; shoulder and elbow pitch about y.
  Upper arm 0.5 m (2.0 kg), forearm 0.4 m (1.2 kg), a 0.2 kg tool link welded at the tip
  (kept as its own body by fusestatic="false", so the 3-D view ends at the tool).
  Inertias are those of solid cylinders (radius 0.04 m) about their centres of mass.
  Gravity 9.81 m/s^2 (MuJoCo's default, copied into Pinocchio).
-->
<robot name="three_link_arm">
  <mujoco>
    <compiler fusestatic="false"/>
  </mujoco>

  <link name="world"/>

  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base"/>
  </joint>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="4.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.1" length="0.1"/></geometry></visual>
  </link>

  <joint name="base_yaw" type="revolute">
    <parent link="base"/>
    <child link="column"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="2.0"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>

  <link name="column">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="3.0"/>
      <inertia ixx="0.0237" ixy="0" ixz="0" iyy="0.0237" iyz="0" izz="0.0024"/>
    </inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></visual>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="column"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="2.2" effort="80" velocity="2.0"/>
    <dynamics damping="0.8"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0425" ixy="0" ixz="0" iyy="0.0425" iyz="0" izz="0.0016"/>
    </inertial>
    <visual><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.5"/></geometry></visual>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4" upper="0.2" effort="40" velocity="2.5"/>
    <dynamics damping="0.4"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0165" ixy="0" ixz="0" iyy="0.0165" iyz="0" izz="0.00096"/>
    </inertial>
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.4"/></geometry></visual>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.4 0 0"/>
  </joint>

  <link name="tool">
    <inertial>
      <origin xyz="0.02 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual><origin xyz="0.02 0 0"/><geometry><sphere radius="0.03"/></geometry></visual>
  </link>
</robot>
