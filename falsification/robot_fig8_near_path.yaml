# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: robot_fig8_near_path
description: >-
  Fig. 8's acute corners across the plausible Kobukis: does any robot of the field model's
  uncertainty (levels.FIELD_UNCERTAINTY) leave the path by more than 0.12 m, a little beyond the
  box's worst corner (latency 0.35 s, TurtleBot's smoother, wheel lag 0.1 s: 0.1146 m)? That is,
  is the worst corner the worst robot? (The case does not judge the path distance on mujoco-field,
  where no argument bounds it: its share of the robots is reported, docs/uncertainty.md.)
base: ../test_cases/paper_fig8_kobuki_acute.yaml
space:
  plant.latency: [0.1, 0.35]                          # s
  plant.smoother: [none, kobuki_core, turtlebot]      # each a third of the axis
  plant.wheel_radius_delta: [-0.0002, 0.0002]         # m, right minus left
  plant.wheel_lag: [0.0, 0.1]                         # s
  plant.gyro_scale_error: [0.0, 2.2]                  # x the published unit's curve
requirement:
  stays_near_path: "always (path_distance <= 0.12)"   # the worst corner plus 5 mm
optimizer: cma
budget: 60
seed: 0
fidelity: mujoco-field
