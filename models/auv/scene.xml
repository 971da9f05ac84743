<!-- The AUV in open water: a sandy seabed 20 m down, blue haze, lights and two cameras.
     World frame: x north, y west, z up (z = -depth); see README.md. -->
<mujoco model="auv scene">
  <include file="auv.xml"/>

  <statistic center="5 -8.5 -10" extent="12"/>

  <visual>
    <headlight diffuse="0.5 0.55 0.6" ambient="0.25 0.3 0.35" specular="0.1 0.1 0.1"/>
    <map fogstart="0.3" fogend="2.5" haze="0.6" znear="0.01" zfar="60"/>
    <rgba fog="0.05 0.22 0.38 1" haze="0.1 0.35 0.55 1"/>
    <global offwidth="1280" offheight="720" azimuth="-90" elevation="-15"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="water" type="skybox" builtin="gradient" rgb1="0.15 0.45 0.7" rgb2="0.01 0.06 0.15"
             width="512" height="512"/>
    <texture name="sand" type="2d" builtin="checker" mark="random" random="0.05" rgb1="0.62 0.56 0.42"
             rgb2="0.55 0.5 0.38" markrgb="0.7 0.65 0.5" width="512" height="512"/>
    <material name="seabed" texture="sand" texrepeat="20 20" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="5 -8 10" dir="0 0 -1" directional="true" diffuse="0.6 0.7 0.8" castshadow="true"/>
    <light name="fill" pos="5 -25 0" dir="0 1 -0.4" diffuse="0.25 0.3 0.35" castshadow="false"/>
    <geom name="seabed" type="plane" pos="5 -8 -20" size="60 60 0.1" material="seabed"
          contype="0" conaffinity="0"/>
    <!-- Looks west (+y) from 13.5 m east of the path, 6 m deep, at its centre (5, -8.5, -10). -->
    <camera name="overview" pos="5 -22 -6" xyaxes="1 0 0 0 4 13.5" fovy="45"/>
  </worldbody>
</mujoco>
