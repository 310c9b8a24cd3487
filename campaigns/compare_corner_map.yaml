# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: compare_corner_map
description: >-
  The corner map (one corner of 0-180 deg, 1.5 m legs, r = 0.05 m) for TFL, TFL with the corner
  strategies rotate and arc, pure pursuit and Regulated Pure Pursuit (their defaults), at the
  Kobuki's 0.2 m/s and at 0.5 m/s.
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84 (the paper's), saturated at 180 deg/s
path:
  corner: {turn_deg: 90, leg_in: 1.5, leg_out: 1.5}
axes:
  path.corner.turn_deg: {linspace: [0, 180, 25]}           # every 7.5 deg
  controller: {values: [python, pure_pursuit, rpp]}
  controller.corner: {values: [none, rotate, arc]}
  controller.speed: {values: [0.2, 0.5]}
  duration: {values: [40]}
sample: grid
fidelity: [kinematic]
