<!--
  Two-link planar arm of the paper's Case A (Shen, Wang, Wen, Lü, Section IV-A):
  m1 = 2, m2 = 1.4 kg; l1 = l2 = 0.8 m; lc1 = lc2 = 0.4 m; I1 = 0.5, I2 = 0.1 kg m^2
  about the centroid, normal to the plane of motion; g = 9.8 m/s^2; viscous friction
  kv1 = 0.8, kv2 = 1.6 N m s (joint damping).

  The arm moves in the vertical x-z plane; both hinges turn about -y, so q = 0 is link 1
  horizontal along +x and q > 0 raises it: the gravity torque on the shoulder is
  g (m1 lc1 + m2 l1) cos q1 + g m2 lc2 cos(q1 + q2). The y axis (plane normal) carries
  I1 / I2; the axis along the link gets a small value, the in-plane axis normal to the
  link the same as the plane normal (a slender rod; this satisfies the triangle
  inequality). Contacts are disabled: the arm is alone and the benchmark has no contact.
  Same joint names and parameters as two_link_arm.urdf.
-->
<mujoco model="two_link_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.8" integrator="RK4">
    <flag contact="disable"/>
  </option>

  <default>
    <joint limited="false" armature="0" frictionloss="0" stiffness="0"/>
    <geom type="capsule" contype="0" conaffinity="0" size="0.04" density="0"/>
    <motor gear="1" ctrllimited="false" forcelimited="false"/>
  </default>

  <visual>
    <global azimuth="90" elevation="-10"/>
  </visual>

  <worldbody>
    <light pos="0 -3 3" dir="0 1 -1"/>
    <geom name="base" type="cylinder" fromto="0 -0.06 0 0 0.06 0" size="0.06" rgba="0.3 0.3 0.3 1"/>
    <body name="link1" pos="0 0 0">
      <joint name="shoulder" type="hinge" axis="0 -1 0" damping="0.8"/>
      <inertial pos="0.4 0 0" mass="2" diaginertia="0.01 0.5 0.5"/>
      <geom name="link1" fromto="0 0 0 0.8 0 0" rgba="0.2 0.4 0.8 1"/>
      <body name="link2" pos="0.8 0 0">
        <joint name="elbow" type="hinge" axis="0 -1 0" damping="1.6"/>
        <inertial pos="0.4 0 0" mass="1.4" diaginertia="0.005 0.1 0.1"/>
        <geom name="link2" fromto="0 0 0 0.8 0 0" size="0.03" rgba="0.9 0.5 0.2 1"/>
        <site name="tool" pos="0.8 0 0" size="0.01"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="elbow" joint="elbow"/>
  </actuator>
</mujoco>
