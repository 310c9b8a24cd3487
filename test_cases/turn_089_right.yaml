# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_089_right
description: 'One corner turning 89 deg to the right: below 90 deg, condition (32) holds and the robot
  keeps its direction to the goal.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.526179, -1.499772]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  # The switch happens on the first line r = 0.05 m before the corner, r sin(89 deg) = 0.0500 m off
  # the second line, from where the robot converges without overshoot (condition (22)): the bound is
  # that, plus 1 mm. Measured: 0.0500 (kinematic, mujoco-ideal), less on mujoco and mujoco-field.
  max_deviation: 0.051
  waypoints: all
  per_fidelity:
    mujoco-field:
      # The derivation above holds for a robot that turns when it switches; mujoco-field's commands
      # act 0.2 s later (the base's dead time), and by then the robot has driven 4 cm toward the
      # corner, so it overshoots the second line. Measured 0.0593 on the nominal field robot (the level's
      # own values, noise seed 0: the one run judged here); not derived, the bound is that run plus
      # 5 mm, a regression bound of the nominal robot (the latency is uncertain: docs/uncertainty.md).
      max_deviation: 0.065
