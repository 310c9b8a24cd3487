# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: corner_map_strategies_fidelity
description: >-
  The strategies' corner map (corner_map_strategies.yaml) on the MuJoCo Kobuki: corners of 0-180 deg
  every 5 deg at the corner map's speeds, r = 0.05 (the Kobuki's), rotate and arc, on mujoco and
  mujoco-field (its default seed), beside kinematic.
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84 (the paper's), saturated at 180 deg/s
path:
  corner: {turn_deg: 90, leg_in: 1.5, leg_out: 1.5}
axes:
  path.corner.turn_deg: {linspace: [0, 180, 37]}           # every 5 deg
  controller.speed: {values: [0.1, 0.2, 0.3, 0.5]}          # m/s, the corner map's
  controller.corner: {values: [rotate, arc]}
  duration: {values: [40]}     # s, as corner_map_strategies.yaml
sample: grid
fidelity: [kinematic, mujoco, mujoco-field]
controller: python
