<!-- aquatic navigation (Supe-RL paper 3.1.2): a ~1 m, 6 kg catamaran drone with two stern
     thrusters floating on a seeded, time-varying wave field.

     MuJoCo has no water. The task (src/sim/tasks/aquatic/aquatic.cc) computes, every physics step, at
     aquatic_hull_samples points along the bottom of each hull box:
       buoyancy  rho*g*A_i*h_i up (h_i: submerged depth of the point below the wave height,
                 clipped to the hull height; A_i: the hull's waterplane area / samples), plus
                 the down-slope push -rho*g*A_i*h_i*grad(eta) of the tilted surface,
       drag      linear + quadratic in the point's velocity relative to the water (its orbital
                 velocity plus the episode's surface current), per body axis (surge, sway,
                 heave), scaled by how wet the point is,
     plus angular damping and the thrust of both thrusters (along the hull axis, at the
     thruster sites), and applies them as the free joint's qfrc_applied (equivalent to
     xfrc_applied, cheaper). Gravity is MuJoCo's.

     What makes it a navigation problem rather than a pointing one (all drawn per episode from
     its seed, none observed):
       - a surface current (tidal, river or wind drift; 0.1-0.4 m/s, at most a third of the
         boat's top speed) carries the boat: pointing at the target now gives a curved, longer
         pursuit path, whatever drifts or turns slowly is carried off, and a policy that only
         reached targets by chance (or by backing up) on still water no longer does; it has
         to keep way on and correct from the bearing alone;
       - the motors lag their command (propeller and motor inertia) and push less astern;
       - the GPS drifts (a correlated error of a few cm) and the compass has a bias and
         noise, so the observed bearing wobbles most when the target is close;
       - the target must be reached within a quarter metre, a quarter of a boat length;
       - the waves are somewhat steeper (up to 1/20) and shorter, so they rock and yaw the
         boat more.

     Conventions: body x forward (bow), y to port (left), z up. Yaw is counter-clockwise from
     world x seen from above; more left thrust than right turns the boat to starboard
     (clockwise, yaw decreases). Pitch is positive bow up.

     Everything is non-colliding (contacts disabled): the boat touches only the computed water.
     The water surface `waves` is a height field on the mocap body `water`, which the task keeps
     under the boat; its elevation is refilled from the wave field for rendering (see
     fill_wave_hfield in src/sim/tasks/aquatic/waves.h: rendered z = geom z + data * size[2]). -->
<mujoco model="aquatic">
  <compiler autolimits="true" angle="radian"/>
  <!-- explicit forces from the state at the start of each step: semi-implicit Euler is stable
       for the stiffest mode (heave, omega ~ 18 rad/s) with a large margin at dt = 0.01 s -->
  <option timestep="0.01" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <!-- no contacts, no constraints: a few hundred mjtNums of stack suffice (MuJoCo uses ~50);
       the default would make every mjData ~10 MB and every mj_resetData a 10 MB memset -->
  <size njmax="10" nconmax="5" nstack="4000"/>

  <visual>
    <global offwidth="1280" offheight="720" azimuth="120" elevation="-25"/>
    <quality shadowsize="2048"/>
    <map znear="0.01" zfar="60" haze="0.4"/>
    <!-- a dim headlight and a low sun: grazing light shades the wave slopes, so the waves read
         in a video; a brighter headlight lights every slope alike and flattens them -->
    <headlight ambient="0.25 0.25 0.25" diffuse="0.25 0.25 0.25" specular="0.05 0.05 0.05"/>
  </visual>

  <custom>
    <!-- thrust of one thruster at action +1, N (two give ~1.1 m/s and ~1.2 rad/s at most) -->
    <numeric name="aquatic_thrust_max" data="10"/>
    <!-- thrust astern at action -1 as a fraction of the above: a propeller shaped for ahead
         pushes less astern (Blue Robotics T200: 4.1 of 5.25 kgf, 0.78) -->
    <numeric name="aquatic_thrust_reverse" data="0.8"/>
    <!-- first-order time constant of each motor's thrust, s: the command is a set point the
         motor and propeller spin up (or down) to -->
    <numeric name="aquatic_thrust_time_constant" data="0.3"/>
    <!-- sea water density, kg/m^3 -->
    <numeric name="aquatic_water_density" data="1025"/>
    <!-- buoyancy/drag sample points along the bottom of each hull box -->
    <numeric name="aquatic_hull_samples" data="4"/>
    <!-- whole-boat drag when wet, per body axis (surge sway heave): linear N s/m, quadratic
         N s^2/m^2. Heave 60 N s/m damps heave, pitch and roll at ~0.3 of critical. -->
    <numeric name="aquatic_drag_linear" data="10 40 60"/>
    <numeric name="aquatic_drag_quadratic" data="6 40 60"/>
    <!-- extra angular damping about body x y z (roll pitch yaw), N m s -->
    <numeric name="aquatic_angular_damping" data="0.5 0.5 0.5"/>
    <!-- targets: distance from the boat (m, [min max]) in a uniformly random direction;
         success within this radius of the boat's centre (m), checked at each control step.
         The paper's 5 cm is half a hull width for a 1 m boat (its GPS error alone is of that
         order); a quarter of a boat length is our default. The marker's ring (geom
         target_ring) shows it. -->
    <numeric name="aquatic_target_distance" data="1.5 4.0"/>
    <numeric name="aquatic_success_radius" data="0.25"/>
    <!-- control period (s, a multiple of the timestep) and timeout (control steps): 25 s,
         three times what a competent drone needs for the farthest target against the
         strongest current (turn, then 4 m at 0.7 m/s), so that a timeout means lost, not
         merely slow or deflected -->
    <numeric name="aquatic_control_dt" data="0.2"/>
    <numeric name="aquatic_max_steps" data="125"/>
    <!-- start pose after a timeout / divergence / restart: x y yaw (m m rad) -->
    <numeric name="aquatic_start" data="0 0 0"/>
    <!-- the wave field, drawn per episode: number of components (<= 8), per-component
         amplitude (m) and wavelength (m) ranges, mean direction uniform in [0, 2pi) with each
         component within +-spread (rad), speed factor range on the deep-water frequency
         sqrt(g*2pi/wavelength); waves build up over the ramp (s) at each episode start.
         Steepness 2a/L is at most 0.05 per component (waves break near 1/7): a moderate
         wind sea with crests up to 15 cm for three components, on 12 cm high hulls -->
    <numeric name="aquatic_wave_components" data="3"/>
    <numeric name="aquatic_wave_amplitude" data="0.02 0.05"/>
    <numeric name="aquatic_wave_length" data="2.0 6.0"/>
    <numeric name="aquatic_wave_spread" data="0.6"/>
    <numeric name="aquatic_wave_speed" data="0.8 1.2"/>
    <numeric name="aquatic_wave_ramp" data="1.0"/>
    <!-- the surface current, m/s [min max], in a uniformly random direction; it builds up and
         crossfades with the waves' ramp -->
    <numeric name="aquatic_current" data="0.1 0.4"/>
    <!-- observation scales: pitch / pitch_scale is clipped to [-1, 1] (rad) -->
    <numeric name="aquatic_pitch_scale" data="0.785398"/>
    <!-- sensors. GPS: each horizontal axis errs by a first-order Gauss-Markov process of this
         std (m) and correlation time (s), an RTK-grade receiver's drift. Compass: white noise
         of this std (rad) on a bias drawn per start, uniform within +- the second value (rad).
         The observation is computed from the measured position and heading. -->
    <numeric name="aquatic_gps_noise" data="0.02 2.0"/>
    <numeric name="aquatic_compass_noise" data="0.02 0.03"/>
    <!-- a tilt beyond this (rad) is a capsize: the episode ends as diverged -->
    <numeric name="aquatic_max_tilt" data="1.2"/>
  </custom>

  <asset>
    <!-- a smooth gradient needs few texels; 512 would cost 0.15 s per scene compile -->
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.15 0.3"
             width="128" height="128"/>
    <texture name="ripples" type="2d" builtin="checker" rgb1="0.12 0.33 0.52"
             rgb2="0.14 0.37 0.57" width="256" height="256"/>
    <material name="water" texture="ripples" texrepeat="40 40" specular="1" shininess="0.6"
              reflectance="0.1" rgba="1 1 1 0.9"/>
    <material name="hull" rgba="0.92 0.92 0.88 1" specular="0.4" shininess="0.5"/>
    <material name="deck" rgba="0.25 0.27 0.3 1"/>
    <material name="accent" rgba="0.95 0.45 0.1 1"/>
    <!-- 20 m x 20 m at 0.25 m spacing (8 nodes on the shortest wave); the elevation spans
         0.8 m, so heights in [-0.4, 0.4] m are shown with the geom 0.4 m below zero -->
    <hfield name="waves" nrow="81" ncol="81" size="10 10 0.8 0.05"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 10" dir="0.5 -0.87 -0.55" diffuse="0.9 0.9 0.85"
           specular="0.3 0.3 0.3" castshadow="true"/>
    <camera name="overview" pos="-6 -6 6" mode="targetbody" target="drone"/>

    <body name="water" mocap="true">
      <geom name="water" type="hfield" hfield="waves" pos="0 0 -0.4" material="water"/>
    </body>

    <body name="target" mocap="true" pos="3 0 0">
      <geom name="target" type="cylinder" size="0.08 0.2" pos="0 0 0.1" material="accent"/>
      <geom name="target_ring" type="cylinder" size="0.25 0.005" rgba="1 0.5 0.1 0.25"/>
    </body>

    <!-- the body frame sits at the centre of the keel plane (hull bottoms) -->
    <body name="drone" pos="0 0 -0.03">
      <freejoint name="drone"/>
      <camera name="chase" mode="track" pos="-2.6 0 1.5" xyaxes="0 -1 0 1.5 0 2.6"/>
      <!-- the hulls carry the buoyancy: boxes 1.0 x 0.1 x 0.12 m, waterplane 0.2 m^2 in all,
           so the 5.97 kg boat floats with a 2.9 cm draft. The masses are placed fore-aft
           symmetric so that it floats level on calm water (centre of mass over the centre of
           buoyancy, x = 0). -->
      <geom name="hull_left" type="box" size="0.5 0.05 0.06" pos="0 0.25 0.06" mass="2.0"
            material="hull"/>
      <geom name="hull_right" type="box" size="0.5 0.05 0.06" pos="0 -0.25 0.06" mass="2.0"
            material="hull"/>
      <geom name="bow_left" type="ellipsoid" size="0.12 0.05 0.06" pos="0.5 0.25 0.06"
            mass="0.05" material="hull"/>
      <geom name="bow_right" type="ellipsoid" size="0.12 0.05 0.06" pos="0.5 -0.25 0.06"
            mass="0.05" material="hull"/>
      <geom name="deck" type="box" size="0.3 0.3 0.01" pos="0 0 0.13" mass="1.0"
            material="deck"/>
      <geom name="electronics" type="box" size="0.12 0.08 0.04" pos="0 0 0.18" mass="0.7"
            material="hull"/>
      <geom name="mast" type="cylinder" size="0.01 0.12" pos="0 0 0.3" mass="0.05"
            material="deck"/>
      <geom name="gps" type="sphere" size="0.03" pos="0 0 0.43" mass="0.02"
            material="accent"/>
      <geom name="pod_left" type="cylinder" size="0.025 0.05" pos="-0.5 0.25 -0.01"
            zaxis="1 0 0" mass="0.05" material="accent"/>
      <geom name="pod_right" type="cylinder" size="0.025 0.05" pos="-0.5 -0.25 -0.01"
            zaxis="1 0 0" mass="0.05" material="accent"/>
      <!-- thrust acts along the body x axis at these points (stern, just below the keel) -->
      <site name="thruster_left" pos="-0.5 0.25 -0.01" size="0.02"/>
      <site name="thruster_right" pos="-0.5 -0.25 -0.01" size="0.02"/>
    </body>
  </worldbody>
</mujoco>
