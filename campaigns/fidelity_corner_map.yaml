# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: fidelity_corner_map
description: >-
  The corner map at the Kobuki's switch radius (0.05 m) on three levels: the ideal unicycle,
  the MuJoCo Kobuki with its limits, and the field set-up (50 Hz, 0.1 s latency, odometry and
  gyro noise) for two noise seeds; the last column shows where a level's outcome differs from
  kinematic's.
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84 (the paper's), 30 s, saturated at 180 deg/s
path:
  corner: {turn_deg: 90, leg_in: 1.5, leg_out: 1.5}   # legs of the shipped corner cases
axes:
  path.corner.turn_deg: {linspace: [0, 180, 37]}       # every 5 deg
  controller.speed: {values: [0.1, 0.2, 0.3, 0.5]}      # m/s
  plant.seed: {values: [0, 1]}                          # mujoco-field's noise; the other levels ignore it
sample: grid
fidelity: [kinematic, mujoco, mujoco-field]
controller: python
