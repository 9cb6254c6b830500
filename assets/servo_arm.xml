<!--
  Small two-link servo arm in a vertical plane, each joint a ROBOTIS Dynamixel
  XM430-W350 (datasheet: mass 82 g, stall torque 4.1 N m at 12 V, gear ratio 353.5),
  driven as MuJoCo users drive hobby servos: <position> actuators with a force range.

  * links: 0.15 m aluminium strips of 0.05 kg (slender rods), the second servo
    (0.082 kg, a 28.5 x 46.5 mm box) at the end of link 1, a 0.05 kg tool block (a
    point) at the end of link 2; centres of mass and inertias about them follow;
  * armature 0.012 kg m^2: reflected rotor inertia, an estimate (ROBOTIS publishes
    none) of the order Menagerie's Dynamixel arms use;
  * damping 0.1 N m s/rad and frictionloss 0.08 N m: estimates of a geared servo's
    back-drive viscous and Coulomb torques (not published);
  * forcerange +-4.1 N m: the stall torque.
  Both hinges turn about -y (as the paper's two-link arm), q = 0 is link 1 along +x.
-->
<mujoco model="servo_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="servo">
      <joint type="hinge" axis="0 -1 0" armature="0.012" damping="0.1" frictionloss="0.08"
          range="-2.6 2.6"/>
      <position kp="20" kv="0.5" forcerange="-4.1 4.1" ctrlrange="-2.6 2.6"/>
      <geom type="capsule" size="0.012" contype="0" conaffinity="0" density="0"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 -1 1" dir="0 1 -1"/>
    <body name="link1" childclass="servo">
      <joint name="shoulder"/>
      <inertial pos="0.1216 0 0" mass="0.132" diaginertia="2e-5 2.9e-4 2.9e-4"/>
      <geom fromto="0 0 0 0.15 0 0" rgba="0.2 0.4 0.8 1"/>
      <body name="link2" pos="0.15 0 0">
        <joint name="elbow"/>
        <inertial pos="0.1125 0 0" mass="0.1" diaginertia="1e-5 2.35e-4 2.35e-4"/>
        <geom fromto="0 0 0 0.15 0 0" rgba="0.9 0.5 0.2 1"/>
        <site name="tool" pos="0.15 0 0" size="0.01"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position class="servo" name="shoulder" joint="shoulder"/>
    <position class="servo" name="elbow" joint="elbow"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0.5 -1.0" ctrl="0.5 -1.0"/>
  </keyframe>
</mujoco>
