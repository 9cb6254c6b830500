<?xml version="1.0"?>
<!--
  Two-link planar arm of the paper's Case A (Shen, Wang, Wen, Lü, Section IV-A), the
  same arm as two_link_arm.xml: m1 = 2, m2 = 1.4 kg; l1 = l2 = 0.8 m; lc1 = lc2 = 0.4 m;
  I1 = 0.5, I2 = 0.1 kg m^2 about the centroid normal to the plane of motion (y here);
  viscous friction kv1 = 0.8, kv2 = 1.6 N m s (<dynamics damping>).

  Moves in the vertical x-z plane; both joints turn about -y, so q = 0 is link 1
  horizontal along +x and q > 0 raises it. URDF cannot state gravity: the paper's
  g = 9.8 m/s^2 is given in the <mujoco><option> extension, which arm_clac reads (MuJoCo
  itself would use 9.81). No effort limits: torques are never clamped. Joints are
  continuous-free revolute joints with a generous range.
-->
<robot name="two_link_arm">
  <mujoco>
    <option timestep="0.001" gravity="0 0 -9.8"/>
  </mujoco>

  <link name="base"/>

  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-12.566" upper="12.566" effort="0" velocity="0"/>
    <dynamics damping="0.8" friction="0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.8"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.8"/></geometry>
    </collision>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-12.566" upper="12.566" effort="0" velocity="0"/>
    <dynamics damping="1.6" friction="0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.8"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.8"/></geometry>
    </collision>
  </link>
</robot>
