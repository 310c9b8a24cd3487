<!--
  The Kobuki (Yujin Robot; the TurtleBot 2 base) as a differential-drive robot, from its
  published parameters. Sources are in each comment (docs/field-model.md lists them all):
    [diff_drive]  kobuki-base/kobuki_core src/driver/diff_drive.cpp
    [conv]        kobuki-base/kobuki_documentation doc/conversions.rst
    [urdf]        kobuki-base/kobuki_ros kobuki_description/urdf/kobuki.urdf.xacro
    [gazebo]      yujinrobot/kobuki kobuki_description/urdf/kobuki_gazebo.urdf.xacro
    [spec]        Yujin Robot's Kobuki specification

  This file is "the Kobuki as it is" (the `mujoco` fidelity level). It holds no controller
  logic. The other levels are made from it in code (harness/plants/kobuki_model.py, through
  mujoco.MjSpec), never by copying this file:
    mujoco-ideal  stiff wheel servos, no torque or speed limits, a grip that never slips;
    mujoco-field  this model, driven at 50 Hz with latency and odometry (in Python);
    per case      wheel friction, a payload on the top plate, each wheel's rolling radius
                  (the axle moves with it) and a first-order lag of the servos' set speed.

  Frames: the world's z is up; the robot's x is forward, y to its left. The base body's
  frame is the URDF's base_link, 0.0102 m above the floor [urdf]. Names, not indices,
  are the interface: base, base_free, wheel_left_joint, wheel_right_joint,
  wheel_left_motor, wheel_right_motor, imu, floor.
-->
<mujoco model="kobuki">
  <compiler angle="radian" autolimits="true"/>

  <!-- Physics step 1 ms (a choice): the default control period 0.01 s is 10 steps and the
       50 Hz field level 20. implicitfast integrates the velocity servos' damping
       implicitly, so a stiff servo stays stable at this step. Elliptic friction cones:
       with pyramidal ones MuJoCo's soft friction lets a wheel creep by several per cent
       at high friction coefficients (measured: 5 % at mu = 10 in a turn). -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic"/>

  <visual>
    <global offwidth="1920" offheight="1080"/>
    <!-- Clipping planes are multiples of the model's extent (0.42 m): far enough for the
         camera to follow the robot 100 m from the origin (Fig. 5-6 runs 60 m out). -->
    <map znear="0.02" zfar="600"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.45 0.45 0.45"/>
  </visual>

  <asset>
    <!-- 1 m squares, so distances can be read off a frame. -->
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.78 0.78 0.76" rgb2="0.66 0.66 0.64" mark="edge" markrgb="0.45 0.45 0.45"/>
    <material name="floor" texture="grid" texrepeat="1 1" texuniform="true"/>
    <material name="shell" rgba="0.13 0.13 0.14 1" specular="0.3" shininess="0.4"/>
    <material name="plate" rgba="0.22 0.22 0.24 1" specular="0.2"/>
    <material name="bumper" rgba="0.07 0.07 0.07 1"/>
    <material name="tyre" rgba="0.04 0.04 0.04 1"/>
    <material name="hub" rgba="0.62 0.62 0.62 1"/>
    <material name="marker" rgba="0.95 0.55 0.05 1" emission="0.3"/>
    <material name="caster" rgba="0.5 0.5 0.5 1"/>
  </asset>

  <default>
    <!-- Collision geoms: hidden in renders (group 3), massless (the inertia comes from the
         URDF's inertial elements below). priority 1: their friction, not the floor's, is the
         contact's, so each part carries the coefficient its comment gives. -->
    <default class="collision">
      <geom group="3" mass="0" priority="1" rgba="0.8 0.2 0.2 0.5"/>
      <!-- Wheels and casters: hard rubber and plastic on a hard floor. With MuJoCo's
           default contact softness (solref 0.02, solimp 0.9 0.95) a loaded wheel sinks
           0.33 mm: its rolling radius, and the distance it drives, shrink by 1 %.
           solref 0.004 s and solimp 0.99 0.999 make that 1.4 um (measured: 8 mm over a
           straight 80 m at 1 m/s, most of it the start from rest). -->
      <default class="rolling">
        <geom solref="0.004 1" solimp="0.99 0.999 0.001"/>
      </default>
    </default>
    <!-- Visual geoms: no contacts, no mass. -->
    <default class="visual">
      <geom group="1" contype="0" conaffinity="0" mass="0"/>
    </default>
  </default>

  <worldbody>
    <!-- No shadows: a directional light's shadow map over an infinite plane is too coarse
         and leaves artefacts in offscreen renders. -->
    <light name="sun" directional="true" pos="0 0 6" dir="0.3 0.2 -1" castshadow="false"
           diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
    <!-- An infinite plane (size 0): the paper's Fig. 5-6 run covers about 40 m. -->
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" friction="1 0.005 0.0001"/>

    <!-- base_link, 0.0102 m above the floor [urdf]. -->
    <body name="base" pos="0 0 0.0102">
      <freejoint name="base_free"/>
      <!-- Mass 2.4 kg, centre of mass at x = +0.01 m, inertia ixx = iyy = 0.019995,
           izz = 0.03675 kg m^2 [urdf]. -->
      <inertial pos="0.01 0 0" mass="2.4" diaginertia="0.019995 0.019995 0.03675"/>

      <!-- Where the gyro and the odometry frame sit: base_link's origin. -->
      <site name="imu" pos="0 0 0" size="0.01" group="4"/>

      <!-- Base collision cylinder: radius 0.178 m, length 0.10938 m, centred 0.0595 m above
           base_link [urdf]. It touches the floor only if the robot tips over. -->
      <geom name="base_collision" class="collision" type="cylinder" size="0.178 0.05469"
            pos="0 0 0.0595" friction="0.5 0.005 0.0001"/>

      <!-- Casters [urdf]: front at x = +0.115 m, back at x = -0.135 m, radius about
           0.017 m. The URDF's numbers put the wheel axles 0.2 mm above the point where the
           wheels touch (0.0102 + 0.025 > 0.035) while the casters touch, so the robot would
           stand on its casters. The real wheels are sprung; here the casters sit 0.5 mm
           above the floor when the wheels touch (centre 0.0175 m above the floor, 0.0075 m
           above base_link at its resting height 0.0100 m): the wheels carry the weight and
           the robot rests, tilted by 0.25 deg, on the front caster (the centre of mass is
           ahead of the axle). Friction 0 in the Gazebo model [gazebo]; here low, 0.05
           (a choice), a stand-in for the casters' rolling drag. -->
      <geom name="caster_front" class="rolling" type="sphere" size="0.017"
            pos="0.115 0 0.0075" friction="0.05 0.005 0.0001"/>
      <geom name="caster_back" class="rolling" type="sphere" size="0.017"
            pos="-0.135 0 0.0075" friction="0.05 0.005 0.0001"/>

      <!-- What the robot looks like: a dark disc 351.5 mm across and 124.8 mm tall [spec]
           (its top 0.1348 m above the floor), a black bumper band, a lighter top plate and
           an orange arrow that marks the heading. -->
      <geom name="shell_visual" class="visual" type="cylinder" size="0.17575 0.0462"
            pos="0 0 0.0684" material="shell"/>
      <geom name="bumper_visual" class="visual" type="cylinder" size="0.1765 0.018"
            pos="0 0 0.045" material="bumper"/>
      <geom name="plate_visual" class="visual" type="cylinder" size="0.165 0.003"
            pos="0 0 0.1176" material="plate"/>
      <geom name="heading_arrow_visual" class="visual" type="box" size="0.045 0.012 0.003"
            pos="0.07 0 0.1216" material="marker"/>
      <geom name="heading_tip_visual" class="visual" type="box" size="0.022 0.022 0.003"
            pos="0.12 0 0.1216" euler="0 0 0.7853981634" material="marker"/>
      <geom name="caster_front_visual" class="visual" type="sphere" size="0.017"
            pos="0.115 0 0.0075" material="caster"/>
      <geom name="caster_back_visual" class="visual" type="sphere" size="0.017"
            pos="-0.135 0 0.0075" material="caster"/>

      <!-- Wheels at y = +-0.115 m (separation 0.230 m [diff_drive]), z = 0.025 m [urdf],
           radius 0.035 m, width 0.021 m [diff_drive, conv]. The URDF's 0.01 kg and
           placeholder inertia are replaced by a choice: 0.05 kg each, the inertia of a solid
           disc (axis m r^2 / 2 = 3.06e-5, across m (3 r^2 + w^2) / 12 = 1.55e-5 kg m^2).
           The hinge axis is +y, so a positive wheel speed drives the robot forward.
           armature 0.002 kg m^2 is the motor's rotor seen through the 6545/132 = 49.58:1
           gearbox [conv]: a choice (the rotor inertia is not published; 1e-6 kg m^2, usual
           for a motor of this size, times 49.58^2 is 2.5e-3).
           The contact geom is a sphere of the wheel's radius: one contact point under the
           axle, so the rolling radius is exactly 0.035 m: the nominal radius; the real
           rolling radius and any left/right difference are not published (plant.wheel_radius
           sets them per case). Wheel-floor friction 1.0: rubber on a hard floor, the Gazebo
           model's mu since June 2013 [gazebo] (10 before; mujoco-ideal keeps 10, a grip that
           never slips). -->
      <body name="wheel_left" pos="0 0.115 0.025">
        <joint name="wheel_left_joint" type="hinge" axis="0 1 0" armature="0.002"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1.55e-5 3.06e-5 1.55e-5"/>
        <geom name="wheel_left_collision" class="rolling" type="sphere" size="0.035"
              friction="1.0 0.005 0.0001"/>
        <geom name="wheel_left_tyre_visual" class="visual" type="cylinder" size="0.035 0.0105"
              euler="1.5707963268 0 0" material="tyre"/>
        <geom name="wheel_left_hub_visual" class="visual" type="box" size="0.024 0.0108 0.006"
              material="hub"/>
      </body>
      <body name="wheel_right" pos="0 -0.115 0.025">
        <joint name="wheel_right_joint" type="hinge" axis="0 1 0" armature="0.002"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1.55e-5 3.06e-5 1.55e-5"/>
        <geom name="wheel_right_collision" class="rolling" type="sphere" size="0.035"
              friction="1.0 0.005 0.0001"/>
        <geom name="wheel_right_tyre_visual" class="visual" type="cylinder" size="0.035 0.0105"
              euler="1.5707963268 0 0" material="tyre"/>
        <geom name="wheel_right_hub_visual" class="visual" type="box" size="0.024 0.0108 0.006"
              material="hub"/>
      </body>
    </body>
  </worldbody>

  <!-- Wheel-speed servos: torque = kv (commanded - actual wheel speed), rad/s at the wheel.
       Speed limit 0.70 m/s [spec] = 20 rad/s at the wheel: ctrlrange. Torque limit
       1.0 N m per wheel, the Gazebo model's [gazebo]: forcerange (the Gazebo plugin reads
       it but sets wheel speeds at once). kv = 0.5 N m s/rad is a choice (the firmware's
       speed PID is published without units, its step response not at all): with the
       inertia one wheel drives (half the robot's, 1.5e-3, plus the armature, 2e-3 kg m^2)
       the servo's time constant is 7 ms, and it reaches the torque limit at a speed error
       of 2 rad/s (0.07 m/s). A case's plant.wheel_lag puts a first-order lag before it. -->
  <actuator>
    <velocity name="wheel_left_motor" joint="wheel_left_joint" kv="0.5"
              ctrlrange="-20 20" forcerange="-1 1"/>
    <velocity name="wheel_right_motor" joint="wheel_right_joint" kv="0.5"
              ctrlrange="-20 20" forcerange="-1 1"/>
  </actuator>
</mujoco>
