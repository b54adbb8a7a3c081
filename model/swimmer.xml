<!-- Swimmer (Coulom 2002; gymnasium's Swimmer-v5, the same as v4): three links in a viscous
     fluid, read by src/sim/tasks/locomotion/locomotion.cc.

     Written here from the standard model's published figures: the same bodies (torso, mid,
     back), joints (slider1 and slider2, the torso's x and y, free_body_rot, its heading,
     motor1_rot and motor2_rot with range -100 100), capsules of 1 m and radius 0.1 at density
     1000, armature 0.1, no contacts at all (every geom contype 0 and conaffinity 0), the fluid
     of density 4000 and viscosity 0.1 that propels it, the two unnamed motors of gear 150 and
     ctrlrange -1 1, and 10 ms RK4 steps.

     Where this file differs from the reference model, none of it physics:
       - the floor is drawn 2 km wide (a plane collides everywhere, whatever its size);
       - materials, colours, the light and the camera's look are our own (rendering only);
       - <compiler autolimits="true"/>, which MuJoCo 2.2 wants; the limited joints still say
         limited as the reference does. -->
<mujoco model="swimmer">
  <compiler angle="degree" inertiafromgeom="true" autolimits="true"/>
  <option density="4000" viscosity="0.1" integrator="RK4" timestep="0.01"/>

  <custom>
    <!-- gymnasium's defaults, the same in v4 and v5 -->
    <numeric name="locomotion_frame_skip" data="4"/>
    <numeric name="locomotion_forward_reward_weight" data="1.0"/>
    <numeric name="locomotion_ctrl_cost_weight" data="0.0001"/>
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
    <texture name="ground" type="2d" builtin="checker" rgb1="0.5 0.65 0.75" rgb2="0.35 0.5 0.6"
             width="256" height="256"/>
    <material name="ground" texture="ground" texuniform="true" texrepeat="0.5 0.5"/>
    <material name="body" rgba="0.85 0.55 0.3 1"/>
    <material name="limb" rgba="0.35 0.45 0.6 1"/>
  </asset>

  <default>
    <geom conaffinity="0" condim="1" contype="0" material="limb"/>
    <joint armature="0.1"/>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 -0.1" size="1000 1000 0.1" condim="3"
          material="ground"/>
    <body name="torso" pos="0 0 0">
      <camera name="track" mode="trackcom" pos="0 -3 3" xyaxes="1 0 0 0 1 1"/>
      <geom name="torso_geom" type="capsule" fromto="1.5 0 0 0.5 0 0" size="0.1" density="1000"
            material="body"/>
      <joint name="slider1" type="slide" axis="1 0 0" pos="0 0 0"/>
      <joint name="slider2" type="slide" axis="0 1 0" pos="0 0 0"/>
      <joint name="free_body_rot" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <body name="mid" pos="0.5 0 0">
        <geom name="mid_geom" type="capsule" fromto="0 0 0 -1 0 0" size="0.1" density="1000"/>
        <joint name="motor1_rot" type="hinge" axis="0 0 1" pos="0 0 0" limited="true"
               range="-100 100"/>
        <body name="back" pos="-1 0 0">
          <geom name="back_geom" type="capsule" fromto="0 0 0 -1 0 0" size="0.1" density="1000"/>
          <joint name="motor2_rot" type="hinge" axis="0 0 1" pos="0 0 0" limited="true"
                 range="-100 100"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor joint="motor1_rot" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="motor2_rot" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
