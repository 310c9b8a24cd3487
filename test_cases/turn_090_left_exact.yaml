# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_090_left_exact
description: 'A corner of exactly 90 deg to the left, the boundary of condition (32). At the switch the
  robot, on the first line and heading along it, has e = -90 deg to the second segment: the law''s denominator
  cos e is exactly 0, so it is floored (to +1e-9, the forward side) and omega saturates at omega_max,
  turning the robot toward the new segment; one control period later e is inside U+ and the robot follows the
  second segment forward to the goal. Condition (32) predicts nothing here (|e| is not below 90 deg, so
  the metric says ''reversed''); the kinematic outcome is decided by the saturation and is asserted as
  forward. A heading perturbed past 90 deg by more than the floor (1e-9) may reverse instead: on mujoco-field the outcome depends on the noise seed.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.5, 1.5]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
# mujoco-field is judged over its noise seeds 0-7 (each must meet the expectation).
plant: {seeds: 8}
expect:
  goal_reached: true
  directions: [forward, forward]
  waypoints: all
  # The robot cuts the corner inside waypoint 1's circle, so it is never farther than r = 0.05 m
  # from the path there; after the switch it converges onto the second line without overshoot
  # (condition (22)). Measured: 0.039 m (kinematic), 0.040 (mujoco-ideal), 0.043 (mujoco).
  max_path_distance: 0.05
  # Finding of the MuJoCo levels: on the boundary the outcome is the sign of the heading error
  # when the segment switches. mujoco-ideal (-1.2e-10 rad) and mujoco (-2.8e-16 rad) lie inside
  # the law's 1e-9 floor band, which takes the forward side: both go forward, as kinematic does.
  # mujoco-field's estimated heading is off by gyro noise of order 1e-3 rad, outside the band,
  # so the side it lands on is the seed's: measured over seeds 0-7, 2 of 8 (seeds 0 and 4) go forward to the goal, 6 of 8 reverse
  # (tfl-harness run --fidelity mujoco-field --json: seeds[]). What holds for every seed: the
  # first segment forward, the second forward or reversed (never missed: the robot turns
  # within the circle). Goal, waypoint count and distance to the path (0.045-0.078 m forward,
  # 4.4 m reversing) are the seed's, so not checked there.
  per_fidelity:
    mujoco-field:
      goal_reached: null
      directions: [forward, [forward, reversed]]
      waypoints: null
      max_path_distance: null
