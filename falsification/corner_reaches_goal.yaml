# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: corner_reaches_goal
description: >-
  The corner space of the issue: turn 0-180 deg, start heading +-0.5 rad, speed 0.1-0.6 m/s, on
  turn_060_left's legs (1.5 m each) and gains. Above 90 deg the robot reverses (condition 32), so
  reaches_goal must be falsified.
base: ../test_cases/turn_060_left.yaml
path:
  corner: {leg_in: 1.5, leg_out: 1.5}     # turn_060_left's legs
space:
  path.corner.turn_deg: [0, 180]
  initial_state.heading: [-0.5, 0.5]
  controller.speed: [0.1, 0.6]
requirement: reaches_goal                 # the base case's expect.stl.reaches_goal
optimizer: cma
budget: 200
seed: 0
fidelity: kinematic
