# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: closed_pentagon
description: 'A closed regular pentagon (side 1.18 m) driven counter-clockwise from a vertex back to it:
  five left turns of 72 deg, all below 90 deg.'
path:
- [0.0, 0.0]
- [0.951057, 0.690983]
- [0.587785, 1.809017]
- [-0.587785, 1.809017]
- [-0.951057, 0.690983]
- [0.0, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.628318530718}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 60
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward, forward, forward, forward]
  # Each of the five 72 deg corners switches r = 0.05 m before it, r sin(72 deg) = 0.0476 m off the
  # next side; no overshoot (condition (22)); plus 1 mm. Measured 0.0471 (kinematic), 0.0439-0.0471 (MuJoCo).
  max_deviation: 0.0486
  waypoints: all
