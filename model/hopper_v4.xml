<!-- Hopper in gymnasium's v4 form (Hopper-v4, where the published scores were measured):
     hopper.xml but for locomotion_version 4, which pays the healthy reward on the step that ends
     an episode by a fall too; v4 and v5 share the model. A planar one-legged hopper, read by
     src/sim/tasks/locomotion/locomotion.cc.

     Written here from the standard model's published figures: the same bodies (torso, thigh,
     leg, foot), joints (rootx, rootz with ref 1.25, rooty, thigh_joint, leg_joint,
     foot_joint), ranges, armature and damping, capsule sizes and places, friction (0.9, the
     foot 2.0), the three unnamed motors of gear 200 and ctrlrange -1 1, and 2 ms RK4 steps.

     Where this file differs from the reference model, none of it physics:
       - the floor is drawn 2 km wide (a plane collides everywhere, whatever its size);
       - materials, colours, the light and the camera are our own (rendering only);
       - <compiler autolimits="true"/>, which MuJoCo 2.2 wants; the limited joints still say
         limited as the reference does. -->
<mujoco model="hopper">
  <compiler angle="degree" inertiafromgeom="true" autolimits="true"/>
  <option integrator="RK4" timestep="0.002"/>

  <custom>
    <!-- gymnasium's defaults, the same in v4 and v5 -->
    <numeric name="locomotion_frame_skip" data="4"/>
    <numeric name="locomotion_forward_reward_weight" data="1.0"/>
    <numeric name="locomotion_ctrl_cost_weight" data="0.001"/>
    <numeric name="locomotion_healthy_reward" data="1.0"/>
    <numeric name="locomotion_reset_noise_scale" data="0.005"/>
    <numeric name="locomotion_max_steps" data="1000"/>
    <!-- the gymnasium version: 5, or 4, which also pays the healthy reward on the step that
         ends an episode by a fall (the published v4 scores were measured that way) -->
    <numeric name="locomotion_version" data="4"/>
  </custom>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.1 0.12 0.2"
             width="256" height="256"/>
    <texture name="ground" type="2d" builtin="checker" rgb1="0.82 0.8 0.76" rgb2="0.62 0.6 0.56"
             width="256" height="256"/>
    <material name="ground" texture="ground" texuniform="true" texrepeat="0.5 0.5"/>
    <material name="body" rgba="0.85 0.55 0.3 1"/>
    <material name="limb" rgba="0.35 0.45 0.6 1"/>
  </asset>

  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom conaffinity="1" condim="1" contype="1" margin="0.001" solimp="0.8 0.8 0.01"
          solref="0.02 1" material="limb"/>
    <motor ctrllimited="true" ctrlrange="-0.4 0.4"/>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="1000 1000 0.125" condim="3" conaffinity="1"
          material="ground"/>
    <body name="torso" pos="0 0 1.25">
      <camera name="track" mode="trackcom" pos="0 -3 -0.25" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 -1.25" armature="0" damping="0"
             stiffness="0" limited="false"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 -1.25" ref="1.25" armature="0"
             damping="0" stiffness="0" limited="false"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0" armature="0" damping="0"
             stiffness="0" limited="false"/>
      <geom name="torso_geom" type="capsule" fromto="0 0 0.2 0 0 -0.2" size="0.05"
            friction="0.9" material="body"/>
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.45" size="0.05"
              friction="0.9"/>
        <body name="leg" pos="0 0 -0.7">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0.25" range="-150 0"/>
          <geom name="leg_geom" type="capsule" fromto="0 0 0.25 0 0 -0.25" size="0.04"
                friction="0.9"/>
          <body name="foot" pos="0.13 0 -0.35">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="-0.13 0 0.1" range="-45 45"/>
            <geom name="foot_geom" type="capsule" fromto="-0.26 0 0.1 0.13 0 0.1" size="0.06"
                  friction="2.0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor joint="thigh_joint" gear="200" ctrlrange="-1 1"/>
    <motor joint="leg_joint" gear="200" ctrlrange="-1 1"/>
    <motor joint="foot_joint" gear="200" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
