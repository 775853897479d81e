<!-- Unitree A1, written for loco_suite from the published masses, inertias, link offsets
     and joint ranges (see docs in loco_suite/walkers/a1.py). Collision primitives only.
     Frames: x forward, y left, z up. Leg order FR, FL, RR, RL. Units: SI. -->
<mujoco model="a1">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="a1">
      <!-- Robot geoms: group 1 (ray casts see only group 0 = terrain), contype 1 /
           conaffinity 0 so that the robot never collides with itself but does with terrain. -->
      <geom contype="1" conaffinity="0" group="1" friction="0.8 0.02 0.01" rgba="0.22 0.22 0.25 1"/>
      <joint type="hinge" armature="0.01" damping="0"/>
      <!-- Paper PD: tau = Kp (q* - q) - Kd qdot, Kp = 100, computed inside every 1 ms
           physics step by MuJoCo; torque clipped at the 33.5 N m motor limit. -->
      <position kp="100" forcerange="-33.5 33.5"/>
      <default class="hip">
        <joint axis="1 0 0" range="-0.80285 0.80285"/>
        <position kv="1" ctrlrange="-0.80285 0.80285"/>
      </default>
      <default class="thigh">
        <joint axis="0 1 0" range="-1.0472 4.18879"/>
        <position kv="2" ctrlrange="-1.0472 4.18879"/>
      </default>
      <default class="calf">
        <joint axis="0 1 0" range="-2.69653 -0.9163"/>
        <position kv="2" ctrlrange="-2.69653 -0.9163"/>
      </default>
      <default class="collision"/>
      <default class="foot">
        <geom type="sphere" size="0.02" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="foot_site">
        <!-- Touch-sensor zone: slightly larger than the foot sphere. -->
        <site type="sphere" size="0.023" rgba="0 0 0 0" group="4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="trunk" childclass="a1">
      <inertial pos="0 0.0041 -0.0005" mass="4.713" diaginertia="0.015853 0.0378 0.045654"/>
      <geom name="trunk" class="collision" type="box" size="0.1335 0.097 0.057" rgba="0.75 0.6 0.15 1"/>
      <site name="imu" pos="0 0 0" size="0.01" group="4"/>
      <site name="head" pos="0.27 0 0" size="0.01" group="4"/>
      <!-- Follows the trunk from the side for renders and videos. -->
      <camera name="tracking" mode="trackcom" pos="0.4 -1.8 0.5" xyaxes="1 0 0 0 0.28 1"/>
      <body name="FR_hip" pos="0.183 -0.047 0">
        <inertial pos="-0.00331 -0.00064 3e-05" mass="0.696" diaginertia="0.000808 0.000553 0.000469"/>
        <joint name="FR_hip_joint" class="hip"/>
        <geom name="FR_hip" class="collision" type="cylinder" size="0.04 0.04" zaxis="0 1 0"/>
        <body name="FR_thigh" pos="0 -0.08505 0">
          <inertial pos="-0.00324 0.02233 -0.02733" mass="1.013" diaginertia="0.005557 0.005139 0.001339"/>
          <joint name="FR_thigh_joint" class="thigh"/>
          <geom name="FR_thigh" class="collision" type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="FR_calf" pos="0 0 -0.2">
            <inertial pos="0.00473 0 -0.13198" mass="0.226" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom name="FR_calf" class="collision" type="capsule" size="0.01" fromto="0 0 0 0 0 -0.18"/>
            <geom name="FR_foot" class="foot" pos="0 0 -0.2"/>
            <site name="FR_foot_site" class="foot_site" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>
      <body name="FL_hip" pos="0.183 0.047 0">
        <inertial pos="-0.00331 0.00064 3e-05" mass="0.696" diaginertia="0.000808 0.000553 0.000469"/>
        <joint name="FL_hip_joint" class="hip"/>
        <geom name="FL_hip" class="collision" type="cylinder" size="0.04 0.04" zaxis="0 1 0"/>
        <body name="FL_thigh" pos="0 0.08505 0">
          <inertial pos="-0.00324 -0.02233 -0.02733" mass="1.013" diaginertia="0.005557 0.005139 0.001339"/>
          <joint name="FL_thigh_joint" class="thigh"/>
          <geom name="FL_thigh" class="collision" type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="FL_calf" pos="0 0 -0.2">
            <inertial pos="0.00473 0 -0.13198" mass="0.226" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom name="FL_calf" class="collision" type="capsule" size="0.01" fromto="0 0 0 0 0 -0.18"/>
            <geom name="FL_foot" class="foot" pos="0 0 -0.2"/>
            <site name="FL_foot_site" class="foot_site" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.183 -0.047 0">
        <inertial pos="0.00331 -0.00064 3e-05" mass="0.696" diaginertia="0.000808 0.000553 0.000469"/>
        <joint name="RR_hip_joint" class="hip"/>
        <geom name="RR_hip" class="collision" type="cylinder" size="0.04 0.04" zaxis="0 1 0"/>
        <body name="RR_thigh" pos="0 -0.08505 0">
          <inertial pos="-0.00324 0.02233 -0.02733" mass="1.013" diaginertia="0.005557 0.005139 0.001339"/>
          <joint name="RR_thigh_joint" class="thigh"/>
          <geom name="RR_thigh" class="collision" type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="RR_calf" pos="0 0 -0.2">
            <inertial pos="0.00473 0 -0.13198" mass="0.226" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom name="RR_calf" class="collision" type="capsule" size="0.01" fromto="0 0 0 0 0 -0.18"/>
            <geom name="RR_foot" class="foot" pos="0 0 -0.2"/>
            <site name="RR_foot_site" class="foot_site" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.183 0.047 0">
        <inertial pos="0.00331 0.00064 3e-05" mass="0.696" diaginertia="0.000808 0.000553 0.000469"/>
        <joint name="RL_hip_joint" class="hip"/>
        <geom name="RL_hip" class="collision" type="cylinder" size="0.04 0.04" zaxis="0 1 0"/>
        <body name="RL_thigh" pos="0 0.08505 0">
          <inertial pos="-0.00324 -0.02233 -0.02733" mass="1.013" diaginertia="0.005557 0.005139 0.001339"/>
          <joint name="RL_thigh_joint" class="thigh"/>
          <geom name="RL_thigh" class="collision" type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="RL_calf" pos="0 0 -0.2">
            <inertial pos="0.00473 0 -0.13198" mass="0.226" diaginertia="0.00340344 0.00339393 3.54834e-05"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom name="RL_calf" class="collision" type="capsule" size="0.01" fromto="0 0 0 0 0 -0.18"/>
            <geom name="RL_foot" class="foot" pos="0 0 -0.2"/>
            <site name="RL_foot_site" class="foot_site" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="FR_hip" joint="FR_hip_joint" class="hip"/>
    <position name="FR_thigh" joint="FR_thigh_joint" class="thigh"/>
    <position name="FR_calf" joint="FR_calf_joint" class="calf"/>
    <position name="FL_hip" joint="FL_hip_joint" class="hip"/>
    <position name="FL_thigh" joint="FL_thigh_joint" class="thigh"/>
    <position name="FL_calf" joint="FL_calf_joint" class="calf"/>
    <position name="RR_hip" joint="RR_hip_joint" class="hip"/>
    <position name="RR_thigh" joint="RR_thigh_joint" class="thigh"/>
    <position name="RR_calf" joint="RR_calf_joint" class="calf"/>
    <position name="RL_hip" joint="RL_hip_joint" class="hip"/>
    <position name="RL_thigh" joint="RL_thigh_joint" class="thigh"/>
    <position name="RL_calf" joint="RL_calf_joint" class="calf"/>
  </actuator>

  <sensor>
    <touch name="FR_foot_touch" site="FR_foot_site"/>
    <touch name="FL_foot_touch" site="FL_foot_site"/>
    <touch name="RR_foot_touch" site="RR_foot_site"/>
    <touch name="RL_foot_touch" site="RL_foot_site"/>
  </sensor>
</mujoco>
