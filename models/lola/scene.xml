<mujoco model="lola scene">
  <!-- Flat-ground scene for the Lola-like biped: floor, light, and the robot of lola.xml.
       Terrain (platforms, stairs) is added by lola_sim.world.scene with MuJoCo's MjSpec. -->
  <include file="lola.xml"/>

  <statistic center="0 0 0.9" extent="2.0"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-20" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="64" height="384"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
    <material name="terrain" rgba="0.55 0.5 0.45 1"/>
  </asset>

  <worldbody>
    <light pos="0 0 3.5" dir="0 0 -1" directional="true"/>
    <!-- contype 1 / conaffinity 1: terrain collides with the robot's collision geoms (contype 2). -->
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" contype="1" conaffinity="1"
      friction="1.0 0.02 0.002"/>
  </worldbody>
</mujoco>
