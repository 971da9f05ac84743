<!-- REMUS 100 in open water: seabed 40 m down, blue haze, lights, cameras. World: x north, y west, z up. -->
<mujoco model="remus100 scene">
  <include file="remus100.xml"/>

  <statistic center="0 -30 -10" extent="60"/>

  <visual>
    <headlight diffuse="0.5 0.55 0.6" ambient="0.25 0.3 0.35" specular="0.1 0.1 0.1"/>
    <map fogstart="0.6" fogend="3.0" haze="0.6" znear="0.002" zfar="8"/>
    <rgba fog="0.05 0.22 0.38 1" haze="0.1 0.35 0.55 1"/>
    <global offwidth="1280" offheight="720" azimuth="-90" elevation="-15"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="water" type="skybox" builtin="gradient" rgb1="0.15 0.45 0.7" rgb2="0.01 0.06 0.15"
             width="512" height="512"/>
    <texture name="sand" type="2d" builtin="checker" mark="random" random="0.05" rgb1="0.62 0.56 0.42"
             rgb2="0.55 0.5 0.38" markrgb="0.7 0.65 0.5" width="512" height="512"/>
    <material name="seabed" texture="sand" texrepeat="40 40" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 10" dir="0 0 -1" directional="true" diffuse="0.6 0.7 0.8" castshadow="true"/>
    <light name="fill" pos="0 -40 0" dir="0 1 -0.4" diffuse="0.25 0.3 0.35" castshadow="false"/>
    <geom name="seabed" type="plane" pos="0 20 -40" size="150 150 0.1" material="seabed" contype="0" conaffinity="0"/>
    <camera name="overview" pos="0 -75 -5" xyaxes="1 0 0 0 0.3 1" fovy="45"/>
  </worldbody>
</mujoco>
