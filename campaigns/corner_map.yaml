# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: corner_map
description: >-
  Where TFL with its supervisor takes a single corner: turn angle 0-180 deg against speed, at the
  Kobuki's switch radius (0.05 m) and the simulation's (0.5 m). Condition (32) predicts forward
  below 90 deg; the map shows the 90 deg boundary and the corners missed below it.
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84 (the paper's), 30 s, saturated at 180 deg/s
path:
  # legs of 1.5 m as in the shipped corner cases (turn_*.yaml)
  corner: {turn_deg: 90, leg_in: 1.5, leg_out: 1.5}
axes:
  path.corner.turn_deg: {linspace: [0, 180, 73]}           # every 2.5 deg
  controller.speed: {values: [0.1, 0.2, 0.3, 0.5]}          # m/s; the Kobuki's 0.2 and up to 0.5
  controller.switch_radius: {values: [0.05, 0.5]}           # m: Kobuki (Fig. 7-8) and simulation (Fig. 5-6)
sample: grid
fidelity: [kinematic]
controller: python
