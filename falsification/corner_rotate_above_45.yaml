# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: corner_rotate_above_45
description: >-
  As corner_rotate_reaches_goal, on corners above the strategy's 45 deg threshold only (46-180
  deg), where the strategy acts on a robot that arrives on the line (a turn starts when the heading
  error to the law's rest heading exceeds 45 deg at the switch).
base: ../test_cases/turn_060_left.yaml
path:
  corner: {leg_in: 1.5}                   # turn_060_left's first leg
fixed:
  controller.corner: rotate
space:
  path.corner.turn_deg: [46, 180]       # where the strategy turns (above rotate_above_deg 45)
  path.corner.leg_out: [0.3, 1.5]
  initial_state.heading: [-0.5, 0.5]
  controller.speed: [0.1, 0.6]
# The base case's goal_reached criterion: its margin (issue 7) is r - |xi1| at the goal, so it slopes
# toward a miss as well as toward a reversal (see corner_missed_below_90).
requirement: goal_reached
optimizer: cma
budget: 300
seed: 0
fidelity: kinematic
