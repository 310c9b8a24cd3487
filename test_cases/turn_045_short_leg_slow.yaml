# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_045_short_leg_slow
description: 'The counterpart of turn_045_short_leg_missed: the same 45 deg corner with its 0.5 m
  outgoing leg at 0.1 m/s: the robot drifts a fifth as far while its heading turns (fast pole 0.36 s: 4 cm
  of travel) and enters the goal circle.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.853553, 0.353553]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.1, switch_radius: 0.05}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  # The goal circle entered with room: the smallest direction margin is 0.043 m (kinematic),
  # 0.041 (mujoco-field, over seeds 0-7; this file runs seed 0).
  waypoints: all
  # The switch puts the robot r sin(45 deg) = 0.0354 m off the second line (measured 0.0346 on
  # kinematic, 0.0347-0.0350 on mujoco-ideal and mujoco); mujoco-field's odometry error adds up to
  # 2.5 mm (0.0372 over the nominal field robot's noise seeds 0-7): the bound is 0.04, r sin(45 deg)
  # plus that measured odometry error rounded up (the nominal robot's, not derived).
  max_deviation: 0.04
