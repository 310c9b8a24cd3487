# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: corner_arc_reaches_goal
description: >-
  The corner space of corner_reaches_goal and corner_missed_below_90 together (turn 0-180 deg,
  start heading +-0.5 rad, speed 0.1-0.6 m/s, outgoing leg 0.3-1.5 m, r = 0.05), with the corner
  strategy arc at its defaults (45 deg, 1.8 rad/s, 3.2 rad/s^2, 22.5 deg). What it still finds is
  what the strategy leaves (README, "Beyond the paper").
base: ../test_cases/turn_060_left.yaml
path:
  corner: {leg_in: 1.5}                   # turn_060_left's first leg
fixed:
  controller.corner: arc
space:
  path.corner.turn_deg: [0, 180]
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
