# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: corner_heads_forward
description: >-
  Where the optimizer matters: a requirement whose robustness slopes toward failure in passing runs
  (the largest heading error, against 90 deg: condition (32) as a formula) on a box whose failing
  part is small (corners up to 92 deg: reversals live in the top few degrees).
base: ../test_cases/turn_060_left.yaml
path:
  corner: {leg_in: 1.5, leg_out: 1.5}     # turn_060_left's legs
space:
  path.corner.turn_deg: [0, 92]
  initial_state.heading: [-0.5, 0.5]
  controller.speed: [0.1, 0.6]
requirement:
  # Condition (32) of the paper: the heading stays strictly within 90 deg (pi/2 rad) of the active segment.
  heads_forward: "always (abs(heading_error) < 1.5707963267948966)"
optimizer: cma
budget: 200
seed: 0
fidelity: kinematic
