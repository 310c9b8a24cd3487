# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: latency_corner_map
description: >-
  The corner outcome on the field level against the two things the paper's experiment did not
  publish that decide it: the command latency (the base's 0.2 s dead time plus the link's) and the
  acceleration limiter the commands pass through, over turn angles around the 90 deg of condition
  (32). At the Kobuki's switch radius (0.05 m) and 0.2 m/s, the paper's Fig. 7-8 set-up.
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84, 0.2 m/s, r = 0.05 m, saturated at 180 deg/s, 30 s
path:
  corner: {turn_deg: 90, leg_in: 1.5, leg_out: 1.5}    # legs of the shipped corner cases
axes:
  path.corner.turn_deg: {linspace: [70, 130, 13]}       # every 5 deg
  plant.latency: {linspace: [0.0, 0.5, 11]}             # s, every 0.05 s; levels.FIELD_UNCERTAINTY: 0.1-0.35
  plant.smoother: {values: [none, kobuki_core, turtlebot]}
sample: grid
fidelity: [mujoco-field]
controller: python
