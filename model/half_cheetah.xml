<!-- HalfCheetah (Wawrzynski 2009, as in gymnasium's HalfCheetah-v5 and -v4, which share one
     model): a planar two-legged runner, read by src/sim/tasks/locomotion/locomotion.cc.

     Written here from the standard model's published figures: the same bodies (torso, bthigh,
     bshin, bfoot, fthigh, fshin, ffoot), joints (rootx, rootz, rooty and one hinge per body),
     ranges, stiffness, damping, armature, capsule sizes and poses, motors (named after their
     joints, gears 120 90 60 120 60 30, ctrlrange -1 1), 10 ms Euler steps and the 14 kg total
     mass. The task finds joints rootx (slide x, qpos[0]) and the motors by name, so
     `--scene` with another copy of the standard model runs the same task.

     Where this file differs from the reference model, none of it physics:
       - the floor is drawn 2 km wide (a plane collides everywhere, whatever its size);
       - materials, colours, the light and the camera are our own (rendering only);
       - <compiler autolimits="true"/>, which MuJoCo 2.2 wants; every limited joint and motor
         still says limited / ctrllimited as the reference does. -->
<mujoco model="half_cheetah">
  <compiler angle="radian" inertiafromgeom="true" settotalmass="14" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 -9.81"/>
  <size nstack="300000"/>

  <custom>
    <!-- the task's numbers, gymnasium v5's defaults (the task uses the same when a scene lacks
         them): physics steps per action, reward weights, reset noise scale, episode length -->
    <numeric name="locomotion_frame_skip" data="5"/>
    <numeric name="locomotion_forward_reward_weight" data="1.0"/>
    <numeric name="locomotion_ctrl_cost_weight" data="0.1"/>
    <numeric name="locomotion_reset_noise_scale" data="0.1"/>
    <numeric name="locomotion_max_steps" data="1000"/>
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
    <joint armature="0.1" damping="0.01" limited="true" solimplimit="0 0.8 0.03"
           solreflimit="0.02 1" stiffness="8"/>
    <geom conaffinity="0" condim="3" contype="1" friction="0.4 0.1 0.1" solimp="0.0 0.8 0.01"
          solref="0.02 1" material="limb"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="1000 1000 40" conaffinity="1" condim="3"
          material="ground"/>
    <body name="torso" pos="0 0 0.7">
      <camera name="track" mode="trackcom" pos="0 -3 0.3" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 0" armature="0" damping="0"
             stiffness="0" limited="false"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 0" armature="0" damping="0"
             stiffness="0" limited="false"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0" armature="0" damping="0"
             stiffness="0" limited="false"/>
      <geom name="torso" type="capsule" fromto="-0.5 0 0 0.5 0 0" size="0.046" material="body"/>
      <geom name="head" type="capsule" pos="0.6 0 0.1" axisangle="0 1 0 0.87" size="0.046 0.15"
            material="body"/>
      <!-- back leg -->
      <body name="bthigh" pos="-0.5 0 0">
        <joint name="bthigh" type="hinge" axis="0 1 0" pos="0 0 0" range="-0.52 1.05"
               stiffness="240" damping="6"/>
        <geom name="bthigh" type="capsule" pos="0.1 0 -0.13" axisangle="0 1 0 -3.8"
              size="0.046 0.145"/>
        <body name="bshin" pos="0.16 0 -0.25">
          <joint name="bshin" type="hinge" axis="0 1 0" pos="0 0 0" range="-0.785 0.785"
                 stiffness="180" damping="4.5"/>
          <geom name="bshin" type="capsule" pos="-0.14 0 -0.07" axisangle="0 1 0 -2.03"
                size="0.046 0.15"/>
          <body name="bfoot" pos="-0.28 0 -0.14">
            <joint name="bfoot" type="hinge" axis="0 1 0" pos="0 0 0" range="-0.4 0.785"
                   stiffness="120" damping="3"/>
            <geom name="bfoot" type="capsule" pos="0.03 0 -0.097" axisangle="0 1 0 -0.27"
                  size="0.046 0.094"/>
          </body>
        </body>
      </body>
      <!-- front leg -->
      <body name="fthigh" pos="0.5 0 0">
        <joint name="fthigh" type="hinge" axis="0 1 0" pos="0 0 0" range="-1 0.7"
               stiffness="180" damping="4.5"/>
        <geom name="fthigh" type="capsule" pos="-0.07 0 -0.12" axisangle="0 1 0 0.52"
              size="0.046 0.133"/>
        <body name="fshin" pos="-0.14 0 -0.24">
          <joint name="fshin" type="hinge" axis="0 1 0" pos="0 0 0" range="-1.2 0.87"
                 stiffness="120" damping="3"/>
          <geom name="fshin" type="capsule" pos="0.065 0 -0.09" axisangle="0 1 0 -0.6"
                size="0.046 0.106"/>
          <body name="ffoot" pos="0.13 0 -0.18">
            <joint name="ffoot" type="hinge" axis="0 1 0" pos="0 0 0" range="-0.5 0.5"
                   stiffness="60" damping="1.5"/>
            <geom name="ffoot" type="capsule" pos="0.045 0 -0.07" axisangle="0 1 0 -0.6"
                  size="0.046 0.07"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="bthigh" joint="bthigh" gear="120"/>
    <motor name="bshin" joint="bshin" gear="90"/>
    <motor name="bfoot" joint="bfoot" gear="60"/>
    <motor name="fthigh" joint="fthigh" gear="120"/>
    <motor name="fshin" joint="fshin" gear="60"/>
    <motor name="ffoot" joint="ffoot" gear="30"/>
  </actuator>
</mujoco>
