# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: zigzag_070_missed
description: 'A zig-zag of eight 0.3 m legs at +-35 deg (every corner turns by 70 deg) at 0.3 m/s with
  the Kobuki''s switch radius: condition (32) predicts forward everywhere, but the closed loop s^2 + k2 s + V k1 turns the
  heading quickly (fast pole 0.38 s) and brings the robot back onto the new line slowly (slow pole 4.3 s,
  1.3 m of travel at 0.3 m/s): on 0.3 m legs it reaches the next corner still off the line. After the
  first corner the robot passes waypoint 2 at 0.0546 m, 4.6 mm outside its circle, and would follow the
  extended line for ever: the run stops there. Condition (32) is necessary, not sufficient.'
path:
- [0.0, 0.0]
- [0.245746, 0.172073]
- [0.491492, 0.0]
- [0.737238, 0.172073]
- [0.982984, 0.0]
- [1.22873, 0.172073]
- [1.474476, 0.0]
- [1.720222, 0.172073]
- [1.965968, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.610865238198}   # along the first leg (35 deg)
controller: {k1: 2, k2: 2.84, speed: 0.3, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
# The outcome does not depend on the noise: the same on every seed 0-7 (mujoco-field: waypoint 2
# entered, waypoint 3 missed, see expect.per_fidelity); each run stops by 3.7 s, so the population is cheap.
plant: {seeds: 8}
expect:
  goal_reached: false
  # Measured closest approach to waypoint 2: 0.0546 m (kinematic), 0.0555 (mujoco-ideal),
  # 0.0575 (mujoco), 0.0561-0.0565 (mujoco-field): missed on every level. The old verdict
  # (forward, "still advancing", then not_reached) fails this case (tests/test_verdicts.py).
  directions: [forward, missed, not_reached, not_reached, not_reached, not_reached, not_reached, not_reached]
  waypoints: 1
  per_fidelity:
    mujoco-field:
      # The base's 0.2 s dead time shifts the miss one corner on: the robot turns later, meets leg 1
      # nearer its end and enters waypoint 2's circle by 2.5 mm (the margin of direction[1], on every
      # seed; closest approach 0.0493 m), then reaches waypoint 3 still off the line and passes it
      # at 0.0678 m (1.36 r): missed, and the run stops there. Condition (32) predicted forward at
      # both corners; still necessary, not sufficient. Measured on the nominal field robot over its
      # noise seeds 0-7, the seeds judged here: the model's own outcome restated, not a prediction.
      directions: [forward, forward, missed, not_reached, not_reached, not_reached, not_reached, not_reached]
      waypoints: 2
