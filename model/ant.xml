<!-- Ant (Schulman et al. 2016; gymnasium's Ant-v5, v4 with locomotion_version 4: the two share
     one model): a four-legged body on a free joint, read by
     src/sim/tasks/locomotion/locomotion.cc.

     Written here from the standard model's published figures: the same bodies (torso, a sphere
     of radius 0.25 at height 0.75; front_left_leg, front_right_leg, back_leg and right_back_leg
     at its centre, each with an aux_<i> hip body and an unnamed ankle body), the free joint
     root, the joints hip_1..hip_4 (about z, range -30 30) and ankle_1..ankle_4 (ranges 30 70,
     -70 -30, -70 -30, 30 70), armature 1 and damping 1, capsules of radius 0.08 (0.2 0.2 per
     hip and thigh segment, 0.4 0.4 per foot segment), density 5, friction 1 0.5 0.5 and margin
     0.01 on every geom, the floor's too, the body colliding with the floor only, the eight
     unnamed motors of gear 150 and ctrlrange -1 1 in the reference's order (hip_4, ankle_4,
     hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3), and 10 ms RK4 steps.

     Where this file differs from the reference model, none of it physics:
       - the floor is drawn 2 km wide (a plane collides everywhere, whatever its size);
       - materials, colours, the light and the camera's look are our own (rendering only);
       - the reference's unused <numeric name="init_qpos"> is left out (gymnasium ignores it);
       - <compiler autolimits="true"/>, which MuJoCo 2.2 wants; the limited joints still say
         limited as the reference does. -->
<mujoco model="ant">
  <compiler angle="degree" inertiafromgeom="true" autolimits="true"/>
  <option integrator="RK4" timestep="0.01"/>

  <custom>
    <!-- gymnasium v5's defaults (the task uses the same when a scene lacks them) -->
    <numeric name="locomotion_frame_skip" data="5"/>
    <numeric name="locomotion_forward_reward_weight" data="1.0"/>
    <numeric name="locomotion_ctrl_cost_weight" data="0.5"/>
    <numeric name="locomotion_contact_cost_weight" data="0.0005"/>
    <numeric name="locomotion_healthy_reward" data="1.0"/>
    <numeric name="locomotion_reset_noise_scale" data="0.1"/>
    <numeric name="locomotion_max_steps" data="1000"/>
    <!-- 5, or 4: no contact forces observed or charged (27 observations), and the healthy
         reward paid on the step that ends an episode too -->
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
    <material name="limb" rgba="0.35 0.45 0.6 1"/>
  </asset>

  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom conaffinity="0" condim="3" density="5.0" friction="1 0.5 0.5" margin="0.01"
          material="limb"/>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 0" size="1000 1000 40" conaffinity="1" condim="3"
          material="ground"/>
    <body name="torso" pos="0 0 0.75">
      <camera name="track" mode="trackcom" pos="0 -3 0.3" xyaxes="1 0 0 0 0 1"/>
      <geom name="torso_geom" type="sphere" pos="0 0 0" size="0.25" material="body"/>
      <joint name="root" type="free" pos="0 0 0" armature="0" damping="0" limited="false"
             margin="0.01"/>
      <body name="front_left_leg" pos="0 0 0">
        <geom name="aux_1_geom" type="capsule" fromto="0 0 0 0.2 0.2 0" size="0.08"/>
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" axis="0 0 1" pos="0 0 0" range="-30 30"/>
          <geom name="left_leg_geom" type="capsule" fromto="0 0 0 0.2 0.2 0" size="0.08"/>
          <body pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" axis="-1 1 0" pos="0 0 0" range="30 70"/>
            <geom name="left_ankle_geom" type="capsule" fromto="0 0 0 0.4 0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0 0 0">
        <geom name="aux_2_geom" type="capsule" fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" axis="0 0 1" pos="0 0 0" range="-30 30"/>
          <geom name="right_leg_geom" type="capsule" fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
          <body pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" axis="1 1 0" pos="0 0 0" range="-70 -30"/>
            <geom name="right_ankle_geom" type="capsule" fromto="0 0 0 -0.4 0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0 0 0">
        <geom name="aux_3_geom" type="capsule" fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" axis="0 0 1" pos="0 0 0" range="-30 30"/>
          <geom name="back_leg_geom" type="capsule" fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
          <body pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" axis="-1 1 0" pos="0 0 0" range="-70 -30"/>
            <geom name="third_ankle_geom" type="capsule" fromto="0 0 0 -0.4 -0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0 0 0">
        <geom name="aux_4_geom" type="capsule" fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" axis="0 0 1" pos="0 0 0" range="-30 30"/>
          <geom name="rightback_leg_geom" type="capsule" fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
          <body pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" axis="1 1 0" pos="0 0 0" range="30 70"/>
            <geom name="fourth_ankle_geom" type="capsule" fromto="0 0 0 0.4 -0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor joint="hip_4" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="ankle_4" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="hip_1" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="ankle_1" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="hip_2" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="ankle_2" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="hip_3" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="ankle_3" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
