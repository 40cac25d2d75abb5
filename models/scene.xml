<mujoco model="sliding_sleeve_scene">
  <include file="sleeve.xml"/>

  <statistic center="0 0 -0.1" extent="1.2"/>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="512"/>
    <texture name="grid" type="2d" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texrepeat="5 5" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <geom name="floor" type="plane" pos="0 0 -0.9" size="0 0 0.05" material="grid" contype="0" conaffinity="0"/>
  </worldbody>

  <keyframe>
    <key name="home" qpos="0" ctrl="0 0"/>
  </keyframe>
</mujoco>
