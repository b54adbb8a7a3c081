<!-- Reacher (gymnasium's Reacher-v5; v4 with locomotion_version 4): a two-link arm in the plane
     reaches for a target, read by src/sim/tasks/locomotion/reacher.cc.

     Written here from the standard model's published figures: the same bodies (body0, body1,
     fingertip, target), joints (joint0, unlimited, and joint1 with range -3 3, both of
     armature 1 and damping 1; target_x and target_y, slides of range -0.27 0.27 with ref 0.1
     and -0.1, so that their positions are the target's place), links of 0.1 m and radius 0.01,
     the fingertip 0.11 beyond body1, the arena's walls at +-0.3, no contacts at all (every geom
     contype 0, the rest conaffinity 0), the two unnamed motors of gear 200 and ctrlrange -1 1,
     gravity 9.81 and 10 ms RK4 steps.

     Where this file differs from the reference model, none of it physics:
       - materials, colours, the light and the top camera are our own (rendering only);
       - <compiler autolimits="true"/>, which MuJoCo 2.2 wants; the limited joints still say
         limited as the reference does. -->
<mujoco model="reacher">
  <compiler angle="radian" inertiafromgeom="true" autolimits="true"/>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.01"/>

  <custom>
    <!-- gymnasium's defaults: 2 physics steps a control step, 50 control steps, weights 1 of
         the distance and of the control cost (v5's code; v4 has the same, fixed) -->
    <numeric name="locomotion_frame_skip" data="2"/>
    <numeric name="locomotion_max_steps" data="50"/>
    <numeric name="locomotion_dist_weight" data="1.0"/>
    <numeric name="locomotion_ctrl_cost_weight" data="1.0"/>
    <!-- 5, or 4: the distance of the state before the step, and 11 observations (v4) -->
    <numeric name="locomotion_version" data="5"/>
  </custom>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>

  <asset>
    <material name="arena" rgba="0.85 0.85 0.82 1"/>
    <material name="wall" rgba="0.75 0.45 0.55 1"/>
    <material name="arm" rgba="0.2 0.45 0.65 1"/>
    <material name="tip" rgba="0.1 0.75 0.6 1"/>
    <material name="target" rgba="0.9 0.2 0.2 1"/>
  </asset>

  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom contype="0" friction="1 0.1 0.1" material="arm"/>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 2" dir="0 0 -1" diffuse="0.5 0.5 0.5"/>
    <camera name="top" pos="0 0 0.85" xyaxes="1 0 0 0 1 0"/>
    <geom name="ground" type="plane" pos="0 0 0" size="1 1 10" contype="0" conaffinity="0"
          material="arena"/>
    <geom name="sideS" type="capsule" fromto="-0.3 -0.3 0.01 0.3 -0.3 0.01" size="0.02"
          conaffinity="0" material="wall"/>
    <geom name="sideE" type="capsule" fromto="0.3 -0.3 0.01 0.3 0.3 0.01" size="0.02"
          conaffinity="0" material="wall"/>
    <geom name="sideN" type="capsule" fromto="-0.3 0.3 0.01 0.3 0.3 0.01" size="0.02"
          conaffinity="0" material="wall"/>
    <geom name="sideW" type="capsule" fromto="-0.3 -0.3 0.01 -0.3 0.3 0.01" size="0.02"
          conaffinity="0" material="wall"/>
    <geom name="root" type="cylinder" fromto="0 0 0 0 0 0.02" size="0.011" contype="0"
          conaffinity="0" material="wall"/>
    <body name="body0" pos="0 0 0.01">
      <geom name="link0" type="capsule" fromto="0 0 0 0.1 0 0" size="0.01"/>
      <joint name="joint0" type="hinge" axis="0 0 1" pos="0 0 0" limited="false"/>
      <body name="body1" pos="0.1 0 0">
        <joint name="joint1" type="hinge" axis="0 0 1" pos="0 0 0" limited="true"
               range="-3.0 3.0"/>
        <geom name="link1" type="capsule" fromto="0 0 0 0.1 0 0" size="0.01"/>
        <body name="fingertip" pos="0.11 0 0">
          <geom name="fingertip" type="sphere" pos="0 0 0" size="0.01" contype="0"
                material="tip"/>
        </body>
      </body>
    </body>
    <body name="target" pos="0.1 -0.1 0.01">
      <joint name="target_x" type="slide" axis="1 0 0" pos="0 0 0" limited="true"
             range="-0.27 0.27" ref="0.1" armature="0" damping="0" stiffness="0"/>
      <joint name="target_y" type="slide" axis="0 1 0" pos="0 0 0" limited="true"
             range="-0.27 0.27" ref="-0.1" armature="0" damping="0" stiffness="0"/>
      <geom name="target" type="sphere" pos="0 0 0" size="0.009" contype="0" conaffinity="0"
            material="target"/>
    </body>
  </worldbody>

  <actuator>
    <motor joint="joint0" gear="200" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="joint1" gear="200" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
