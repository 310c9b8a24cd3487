# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: missed_frontier_zigzag
description: >-
  The zig-zag counterpart of missed_frontier: eight legs turning alternately left and right by
  the same angle, against speed and leg length, at the Kobuki's switch radius (0.05 m). README
  "Condition (32) is not enough" tabulates the smallest turn that misses a waypoint.
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84 (the paper's), 30 s, saturated at 180 deg/s; starts along +x
path:
  zigzag: {n: 8, leg: 0.5, turn_deg: 45}
axes:
  path.zigzag.turn_deg: {linspace: [1, 89, 89]}             # every 1 deg below 90
  controller.speed: {values: [0.1, 0.2, 0.3, 0.5, 0.7, 1.0]} # m/s
  path.zigzag.leg: {values: [0.3, 0.5, 1.0]}                 # m
  controller.switch_radius: {values: [0.05]}                 # m: the Kobuki's (Fig. 7-8)
  duration: {values: [100]}                                  # s: 8 m of path at 0.1 m/s
sample: grid
fidelity: [kinematic]
controller: python
