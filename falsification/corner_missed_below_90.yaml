# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: corner_missed_below_90
description: >-
  The missed-waypoint mode, unaided: corners strictly below 90 deg (condition 32 predicts forward
  everywhere), outgoing leg 0.3-1.5 m, speed 0.1-0.6 m/s, r = 0.05. A falsifying scenario here is
  a goal never reached although no corner reverses: the robot passes the last waypoint outside its
  switch circle.
base: ../test_cases/turn_060_left.yaml
path:
  corner: {leg_in: 1.5}                   # turn_060_left's first leg
space:
  path.corner.turn_deg: [0, 89]
  path.corner.leg_out: [0.3, 1.5]
  controller.speed: [0.1, 0.6]
# The base case's goal_reached criterion: its margin (issue 7) is r - |xi1| at the goal, so it slopes
# toward a miss; expect.stl.reaches_goal's robustness does not (see the README).
requirement: goal_reached
optimizer: cma
budget: 300
seed: 0
fidelity: kinematic
