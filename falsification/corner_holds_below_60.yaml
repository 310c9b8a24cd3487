# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: corner_holds_below_60
description: >-
  A space where the requirement holds: corners of 0-60 deg at 0.1-0.2 m/s with a switch radius of
  0.5 m, on turn_060_left's legs (1.5 m each). Below 90 deg condition (32) predicts forward, and
  with r = 0.5 at these speeds no waypoint is missed: the search must report not falsified.
base: ../test_cases/turn_060_left.yaml
path:
  corner: {leg_in: 1.5, leg_out: 1.5}     # turn_060_left's legs
fixed:
  controller.switch_radius: 0.5
space:
  path.corner.turn_deg: [0, 60]
  controller.speed: [0.1, 0.2]
# The base case's goal_reached criterion: its margin (issue 7) is r - |xi1| at the goal, how far the
# robot was from passing beside the goal circle. (An STL goal formula's robustness in a run that
# reaches the goal is only how deep the last sample lands in the circle, at most speed * period:
# see the README.)
requirement: goal_reached
optimizer: cma
budget: 100
seed: 0
fidelity: kinematic
