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
requirement:
  # The goal circle is the switch circle of the last waypoint: r = 0.5 here (fixed above).
  reaches_goal: "eventually ((segments_left < 0.5) and (goal_distance <= 0.5))"
optimizer: cma
budget: 100
seed: 0
fidelity: kinematic
