<!-- Walker2d (Erez, Tassa and Todorov 2011, as in gymnasium's Walker2d-v5): a planar biped,
     read by src/sim/tasks/locomotion/locomotion.cc. walker2d_v4.xml is the v4 form.

     Written here from the standard model's published figures: the same bodies (torso, thigh,
     leg, foot, thigh_left, leg_left, foot_left), joints (rootx, rootz with ref 1.25, rooty,
     thigh_joint, leg_joint, foot_joint and the three *_left_joint), ranges, armature 0.01 and
     damping 0.1, capsule sizes and places, density 1000, friction (0.9 on the body, 1.9 on both
     feet as v5 has it, 0.7 on the floor), contacts of the body with the floor only, the six
     unnamed motors of gear 100 and ctrlrange -1 1, and 2 ms RK4 steps.

     Where this file differs from the reference model, none of it physics:
       - the capsules are given by fromto, the reference's by pos, size and quat: the same
         segments, so the same masses and inertias;
       - its figures in round numbers: the reference writes some as the doubles its coordinate
         conversion left (0.19999999999999996 for 0.2, 0.70000000000000007 for 0.7, ...), one
         bit apart. The compiled models differ only there, so long episodes drift apart in
         rounding (rounding the reference's figures gives this file's episodes exactly);
       - the floor is drawn 2 km wide (a plane collides everywhere, whatever its size);
       - materials, colours, the light and the camera's look are our own (rendering only);
       - <compiler autolimits="true"/>, which MuJoCo 2.2 wants; the limited joints still say
         limited as the reference does. -->
<mujoco model="walker2d">
  <compiler angle="degree" inertiafromgeom="true" autolimits="true"/>
  <option integrator="RK4" timestep="0.002"/>

  <custom>
    <!-- gymnasium v5's defaults (the task uses the same when a scene lacks them) -->
    <numeric name="locomotion_frame_skip" data="4"/>
    <numeric name="locomotion_forward_reward_weight" data="1.0"/>
    <numeric name="locomotion_ctrl_cost_weight" data="0.001"/>
    <numeric name="locomotion_healthy_reward" data="1.0"/>
    <numeric name="locomotion_reset_noise_scale" data="0.005"/>
    <numeric name="locomotion_max_steps" data="1000"/>
    <numeric name="locomotion_version" data="5"/>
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
    <material name="right" rgba="0.35 0.45 0.6 1"/>
    <material name="left" rgba="0.55 0.35 0.6 1"/>
  </asset>

  <default>
    <joint armature="0.01" damping="0.1" limited="true"/>
    <geom conaffinity="0" condim="3" contype="1" density="1000" friction="0.7 0.1 0.1"
          material="right"/>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="1000 1000 40" conaffinity="1" condim="3"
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
          <body name="foot" pos="0.2 0 -0.35">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="-0.2 0 0.1" range="-45 45"/>
            <geom name="foot_geom" type="capsule" fromto="-0.2 0 0.1 0 0 0.1" size="0.06"
                  friction="1.9"/>
          </body>
        </body>
      </body>
      <body name="thigh_left" pos="0 0 -0.2">
        <joint name="thigh_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_left_geom" type="capsule" fromto="0 0 0 0 0 -0.45" size="0.05"
              friction="0.9" material="left"/>
        <body name="leg_left" pos="0 0 -0.7">
          <joint name="leg_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0.25" range="-150 0"/>
          <geom name="leg_left_geom" type="capsule" fromto="0 0 0.25 0 0 -0.25" size="0.04"
                friction="0.9" material="left"/>
          <body name="foot_left" pos="0.2 0 -0.35">
            <joint name="foot_left_joint" type="hinge" axis="0 -1 0" pos="-0.2 0 0.1"
                   range="-45 45"/>
            <geom name="foot_left_geom" type="capsule" fromto="-0.2 0 0.1 0 0 0.1" size="0.06"
                  friction="1.9" material="left"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor joint="thigh_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="leg_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="foot_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="thigh_left_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="leg_left_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="foot_left_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
