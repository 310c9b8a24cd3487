# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_090_left_exact
description: 'A corner of exactly 90 deg to the left, the boundary of condition (32). At the switch the
  robot, on the first line and heading along it, has e = -90 deg to the second segment: the law''s denominator
  cos e is exactly 0, so it is floored (to +1e-9, the forward side) and omega saturates at omega_max,
  turning the robot toward the new segment; one control period later e is inside U+ and the robot follows the
  second segment forward to the goal. Condition (32) predicts nothing here (|e| is not below 90 deg, so
  the metric says ''reversed''); the kinematic outcome is decided by the saturation and is asserted as
  forward. A heading perturbed past 90 deg by more than the floor (1e-9) may reverse instead: the mujoco-field level does, on the right turn.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.5, 1.5]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  # Finding of the MuJoCo levels (tfl-harness compare): on the boundary the outcome is the
  # sign of the heading error when the segment switches. mujoco-ideal arrives heading
  # -1.2e-10 rad and mujoco -2.8e-16 rad, both inside the law's 1e-9 floor band, which takes
  # the forward side: both go forward, as kinematic does. mujoco-field's estimated heading
  # (+8e-4 rad of gyro noise) puts e inside U+ here: forward too.
