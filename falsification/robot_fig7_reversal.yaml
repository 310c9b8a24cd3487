# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: robot_fig7_reversal
description: >-
  Fig. 7's reversal across the plausible Kobukis: search the field model's uncertainty (the box of
  levels.FIELD_UNCERTAINTY, the base case's plant.uncertain: default) for a robot on which the
  obtuse corner (92.86 deg) does not reverse. Of 64 robots drawn from the same box 8 do not (latency
  0.30 s or more with a smoother), so the search should find one.
base: ../test_cases/paper_fig7_kobuki_obtuse.yaml
space:
  plant.latency: [0.1, 0.35]                          # s
  plant.smoother: [none, kobuki_core, turtlebot]      # each a third of the axis
  plant.wheel_radius_delta: [-0.0002, 0.0002]         # m, right minus left
  plant.wheel_lag: [0.0, 0.1]                         # s
  plant.gyro_scale_error: [0.0, 2.2]                  # x the published unit's curve
requirement: direction[1]                             # segment 1 reversed (its margin: how firmly)
optimizer: cma
budget: 60
seed: 0
fidelity: mujoco-field
