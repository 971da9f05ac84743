<!--
  REMUS 100 (models/remus100/README.md): a free body for vehicle.model = "remus100" on the MuJoCo plant.

  Frames as models/auv: the MJCF world is x north, y west, z up (z = -depth); the body frame of `remus100`
  is x forward, y port, z up, with its origin at the CO (Fossen's body frame x forward, y starboard, z down,
  turned 180 degrees about x). The free joint's qpos is the CO's position and the body's orientation in that
  world; auv_mujoco.components.plants.remus_mujoco converts to and from NED eta, nu.

  Rigid body: PythonVehicleSimulator's spheroid of sea water (L = 1.6 m, D = 0.19 m, rho = 1026 kg/m^3):
  mass 31.03 kg with its CG 2 cm below the CO (pos z = -0.02 here, z up). The plant patches mass, CG and
  inertia from [remus100] (so this file and the analytic plant cannot disagree). Gravity is off: weight and
  buoyancy are applied with the other hydrodynamic forces (restoring moment of the CG offset); added mass is
  added to MuJoCo's mass matrix within every RK4 stage.

  The geoms only draw the vehicle (no mass, no contact): a 1.6 m hull of 19 cm diameter with a rounded nose
  and a tapered tail, two rudder fins and two stern planes at the tail (x = -L/2), and a three-bladed
  propeller behind them.

  Actuators: delta_r, delta_s (rad) and n (rpm) are first-order filters (T_delta, T_n, patched from
  [actuators]) whose state the plant reads to compute the fin and propeller forces; they apply no force
  themselves (gain 0).
-->
<mujoco model="remus100">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.01" integrator="RK4" gravity="0 0 0" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="remus">
      <geom contype="0" conaffinity="0" density="0" group="2"/>
      <site group="3" size="0.015" rgba="1 0 0 1"/>
      <default class="fin">
        <geom type="box" size="0.045 0.004 0.075" material="fin_black"/>
      </default>
      <default class="blade">
        <geom type="box" size="0.004 0.014 0.05" material="propeller_grey"/>
      </default>
      <default class="servo">
        <general dyntype="filter" dynprm="0.1" gaintype="fixed" gainprm="0" biastype="none"
                 ctrllimited="true" actlimited="true"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="hull_yellow" rgba="0.98 0.72 0.05 1" specular="0.6" shininess="0.5"/>
    <material name="nose_black" rgba="0.08 0.08 0.08 1" specular="0.3"/>
    <material name="band_grey" rgba="0.35 0.36 0.38 1" specular="0.5"/>
    <material name="fin_black" rgba="0.1 0.1 0.12 1" specular="0.2"/>
    <material name="propeller_grey" rgba="0.55 0.57 0.6 1" specular="0.8" shininess="0.8"/>
    <material name="sensor_blue" rgba="0.15 0.35 0.8 1"/>
  </asset>

  <worldbody>
    <body name="remus100" pos="0 0 0" childclass="remus">
      <freejoint name="free"/>
      <inertial pos="0 0 -0.02" mass="31.03" diaginertia="0.1120 4.6728 4.6728"/>

      <geom name="hull" type="cylinder" size="0.095 0.58" pos="0.02 0 0" euler="0 1.5707963 0" material="hull_yellow"/>
      <geom name="nose" type="ellipsoid" size="0.2 0.095 0.095" pos="0.6 0 0" material="nose_black"/>
      <geom name="tail_cone" type="ellipsoid" size="0.26 0.095 0.095" pos="-0.54 0 0" material="hull_yellow"/>
      <geom name="band" type="cylinder" size="0.0965 0.02" pos="0.2 0 0" euler="0 1.5707963 0" material="band_grey"/>
      <geom name="rudder_top" class="fin" pos="-0.72 0 0.11"/>
      <geom name="rudder_bottom" class="fin" pos="-0.72 0 -0.11"/>
      <geom name="stern_port" class="fin" pos="-0.72 0.11 0" euler="1.5707963 0 0"/>
      <geom name="stern_starboard" class="fin" pos="-0.72 -0.11 0" euler="1.5707963 0 0"/>
      <geom name="propeller_hub" type="cylinder" size="0.02 0.03" pos="-0.8 0 0" euler="0 1.5707963 0"
            material="propeller_grey"/>
      <geom name="blade_1" class="blade" pos="-0.81 0 0.05" euler="0.35 0 0"/>
      <geom name="blade_2" class="blade" pos="-0.81 0.0433 -0.025" euler="2.4444 0 0"/>
      <geom name="blade_3" class="blade" pos="-0.81 -0.0433 -0.025" euler="-1.7500 0 0"/>
      <geom name="dvl_pod" type="cylinder" size="0.03 0.012" pos="0.35 0 -0.095" material="sensor_blue"/>

      <site name="co" pos="0 0 0"/>
      <site name="cg" pos="0 0 -0.02"/>
      <site name="propeller" pos="-0.8 0 0"/>
      <site name="fins" pos="-0.8 0 0"/>
      <camera name="chase" pos="-3.5 1.4 1.1" xyaxes="-1 -2.5 0 2 -0.8 7.25" fovy="45"/>
    </body>
  </worldbody>

  <actuator>
    <!-- limits and time constants: [actuators] fin_limit, rpm_limit, fin_time_constant, rpm_time_constant -->
    <general name="delta_r" class="servo" site="fins" gear="0 0 0 0 0 1" ctrlrange="-0.2618 0.2618" actrange="-0.2618 0.2618"/>
    <general name="delta_s" class="servo" site="fins" gear="0 0 0 0 1 0" ctrlrange="-0.2618 0.2618" actrange="-0.2618 0.2618"/>
    <general name="n" class="servo" site="propeller" gear="1 0 0 0 0 0" dynprm="1.0" ctrlrange="-1525 1525" actrange="-1525 1525"/>
  </actuator>
</mujoco>
