# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: corner_rotate_above_45_until5
description: >-
  As corner_rotate_above_45 with the turn ending below 5 deg instead of the Rotation Shim's 22.5:
  the robot hands back to the law nearly aligned with the new leg.
base: ../test_cases/turn_060_left.yaml
path:
  corner: {leg_in: 1.5}                   # turn_060_left's first leg
fixed:
  controller.corner: rotate
  controller.rotate_until_deg: 5          # hand back nearly aligned: at 22.5 deg the short legs are missed at speed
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
