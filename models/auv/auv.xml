<!--
  A torpedo-shaped AUV for the 5-DOF model of the paper (Section II, Eqs 4-5).

  Frames (stated once, see README.md): the MJCF world is x north, y west,
  z up.  The joint axes are chosen so that qpos = (x, y, z, psi, theta) are
  the paper's NED values: x north, y east, z depth (positive down), yaw psi
  about the downward vertical, pitch theta about the yawed starboard axis
  (nose up positive).  Roll is held at 0 (Remark 1): there is no roll joint.
  Body frame of `auv`: x forward, y port, z up (NED body frame turned 180
  degrees about x), origin at the centre of gravity.

  Rigid body: a neutrally buoyant solid ellipsoid of sea water (rho = 1025
  kg/m^3, semi-axes 0.6 x 0.0763 x 0.0763 m): mass 15 kg, inertia
  m(b^2+c^2)/5 and m(a^2+b^2)/5.  Table 2's m_jj are totals (rigid body plus
  added mass); auv_mujoco.components.plants.mujoco_plant applies the difference as
  added mass, solved within each integration stage.  Gravity is off: weight
  and buoyancy cancel; the restoring pitch moment rho g BG W sin(theta) of
  the centre of buoyancy (site `cob`, BG above the CG) is applied as a
  generalized force by the plant.

  The numbers below are those of models/paper.toml; the plant patches mass,
  ranges and timestep from the scenario it is given (tests/test_mujoco_model.py
  checks that this file and paper.toml agree).
-->
<mujoco model="auv">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="RK4" gravity="0 0 0" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="auv">
      <geom contype="0" conaffinity="0" density="0" group="2"/>
      <site group="3" size="0.015" rgba="1 0 0 1"/>
      <default class="hull">
        <geom type="ellipsoid" material="hull_yellow"/>
      </default>
      <default class="fin">
        <geom type="box" size="0.06 0.003 0.07" material="fin_black"/>
      </default>
      <default class="blade">
        <geom type="box" size="0.004 0.012 0.045" material="propeller_grey"/>
      </default>
      <default class="slide">
        <joint type="slide" limited="false" damping="0" armature="0"/>
      </default>
      <default class="hinge">
        <joint type="hinge" limited="false" damping="0" armature="0"/>
      </default>
      <default class="thrust">
        <general dyntype="none" gaintype="fixed" biastype="none" ctrllimited="true"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="hull_yellow" rgba="0.98 0.78 0.05 1" specular="0.6" shininess="0.5"/>
    <material name="nose_black" rgba="0.08 0.08 0.08 1" specular="0.3"/>
    <material name="fin_black" rgba="0.1 0.1 0.12 1" specular="0.2"/>
    <material name="propeller_grey" rgba="0.55 0.57 0.6 1" specular="0.8" shininess="0.8"/>
    <material name="sensor_blue" rgba="0.15 0.35 0.8 1"/>
  </asset>

  <worldbody>
    <body name="auv" pos="0 0 0" childclass="auv">
      <!-- Generalized coordinates in the paper's NED values: x north, y east
           (axis -y_world), z depth (axis -z_world), psi about down, theta
           about the yawed starboard axis (-y of the body frame). -->
      <joint name="x" class="slide" axis="1 0 0"/>
      <joint name="y" class="slide" axis="0 -1 0"/>
      <joint name="z" class="slide" axis="0 0 -1"/>
      <joint name="yaw" class="hinge" axis="0 0 -1"/>
      <joint name="pitch" class="hinge" axis="0 -1 0"/>
      <inertial pos="0 0 0" mass="15.0" diaginertia="0.034935 1.097467 1.097467"/>

      <geom name="hull" class="hull" size="0.6 0.0763 0.0763"/>
      <geom name="nose_cone" type="ellipsoid" size="0.08 0.05 0.05" pos="0.53 0 0" material="nose_black"/>
      <geom name="fin_top" class="fin" pos="-0.48 0 0.09"/>
      <geom name="fin_bottom" class="fin" pos="-0.48 0 -0.09"/>
      <geom name="fin_port" class="fin" pos="-0.48 0.09 0" euler="1.5707963 0 0"/>
      <geom name="fin_starboard" class="fin" pos="-0.48 -0.09 0" euler="1.5707963 0 0"/>
      <geom name="propeller_hub" type="cylinder" size="0.018 0.03" pos="-0.62 0 0" euler="0 1.5707963 0"
            material="propeller_grey"/>
      <geom name="blade_1" class="blade" pos="-0.64 0 0.04" euler="0.35 0 0"/>
      <geom name="blade_2" class="blade" pos="-0.64 0.0346 -0.02" euler="2.4444 0 0"/>
      <geom name="blade_3" class="blade" pos="-0.64 -0.0346 -0.02" euler="-1.7500 0 0"/>
      <geom name="dvl_pod" type="cylinder" size="0.02 0.01" pos="0.2 0 -0.075" material="sensor_blue"/>

      <!-- Thruster on the body x axis through the CG: surge force, no moment. -->
      <site name="thruster" pos="-0.62 0 0"/>
      <!-- CG: pitch and yaw moments about the NED body axes (y starboard = -y here, z down = -z here). -->
      <site name="cg" pos="0 0 0"/>
      <!-- Centre of buoyancy, BG = restoring / (m g) = 5 / (15 * 9.81) m above the CG. -->
      <site name="cob" pos="0 0 0.034"/>
      <site name="imu" pos="0 0 0"/>
      <site name="dvl" pos="0.2 0 -0.08"/>

      <camera name="chase" pos="-2.5 1.0 0.8" xyaxes="-1 -2.5 0 2 -0.8 7.25" fovy="45"/>
    </body>
  </worldbody>

  <actuator>
    <!-- tau_u (N), tau_q and tau_r (N m) of Eq. (2); ranges are actuators.limits. -->
    <general name="tau_u" class="thrust" site="thruster" gear="1 0 0 0 0 0" ctrlrange="-200 200"/>
    <general name="tau_q" class="thrust" site="cg" gear="0 0 0 0 -1 0" ctrlrange="-240 240"/>
    <general name="tau_r" class="thrust" site="cg" gear="0 0 0 0 0 -1" ctrlrange="-240 240"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <velocimeter name="body_velocity" site="dvl"/>
    <gyro name="body_rate" site="imu"/>
  </sensor>

  <keyframe>
    <!-- Section V initial state: eta = (1.5, 9.5, 9.5, theta 0, psi 0), nu = 0; qpos = (x, y, z, psi, theta). -->
    <key name="initial" qpos="1.5 9.5 9.5 0 0" qvel="0 0 0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
