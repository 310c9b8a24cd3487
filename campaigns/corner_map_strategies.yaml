# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: corner_map_strategies
description: >-
  The corner map (campaigns/corner_map.yaml: one corner of 0-180 deg, 1.5 m legs, at the corner
  map's speeds) with each corner strategy beside the paper's supervisor (controller.corner: none,
  rotate, arc), at the Kobuki's switch radius (0.05 m) and the simulation's (0.5 m).
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84 (the paper's), 30 s, saturated at 180 deg/s
path:
  corner: {turn_deg: 90, leg_in: 1.5, leg_out: 1.5}
axes:
  path.corner.turn_deg: {linspace: [0, 180, 73]}           # every 2.5 deg
  controller.speed: {values: [0.1, 0.2, 0.3, 0.5]}          # m/s, the corner map's
  controller.corner: {values: [none, rotate, arc]}
  controller.switch_radius: {values: [0.05, 0.5]}
  duration: {values: [40]}     # s: the base's 30 s leave no room for the turns at 0.1 m/s (3 m of legs take 30 s)
sample: grid
fidelity: [kinematic]
controller: python
