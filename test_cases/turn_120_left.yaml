# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_120_left
description: 'One corner turning 120 deg to the left: above 90 deg, condition (32) fails at the switch
  and the robot reverses along the second segment.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [0.75, 1.299038]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: false
  directions: [forward, reversed]
  stl:
    # The goal circle (r = controller.switch_radius = 0.05) is never entered.
    misses_goal: "always (goal_distance > 0.05)"
    # On segment 1 the robot backs away at more than half the speed (0.2 m/s): a reversal, not a stall.
    # (active_segment is an index: > 0.5 reads "segment 1 or later" with a margin of 0.5 rather than 0.)
    reverses: "eventually ((active_segment > 0.5) and (progress_rate <= -0.1))"
