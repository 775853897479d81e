<!-- Global settings for every loco_suite arena (replaces composer's base arena.xml).
     Pyramidal friction cone (about 2x faster than elliptic, 4.5x on heightfields), no noslip
     iterations (composer's default of 5 makes the physics 2.7x slower), 1 ms timestep (paper),
     implicitfast integration so the PD damping (actuator kv) is integrated implicitly. -->
<mujoco model="loco_arena">
  <compiler angle="radian" boundmass="1e-5" boundinertia="1e-11"/>
  <option timestep="0.001" cone="pyramidal" noslip_iterations="0" integrator="implicitfast"
          gravity="0 0 -9.81"/>
  <visual>
    <map znear="0.01"/>
    <headlight diffuse=".6 .6 .6" ambient=".3 .3 .3" specular="0 0 0"/>
    <quality shadowsize="4096"/>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0"
             width="512" height="3072"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
    <material name="obstacle" rgba="0.75 0.45 0.25 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"
           castshadow="true"/>
  </worldbody>
</mujoco>
