# yaml-language-server: $schema=../harness/falsify/schema/falsify.schema.json
name: robot_fig8_waypoint_2
description: >-
  Fig. 8's acute corners across the plausible Kobukis: search the field model's uncertainty
  (levels.FIELD_UNCERTAINTY) for a robot that misses waypoint 2. Every robot of a 64-robot
  population enters it, and so do the 100 robots of each of three CMA-ES searches (seeds 0-2, least
  robustness 0.0205 m); yet 3 of the 896 runs of a Sobol' design miss it: kobuki_core's limiter with
  a latency of 0.34 s or more and a wheel lag of 0.09 s or more, a corner of the box (0.2 % of it)
  where the robot oscillates about leg 1 and passes the waypoint outside its circle. The margin
  (r - |xi1| where the robot enters the circle) falls off a cliff there rather than slope toward it,
  so the search has nothing to follow: a falsifier that finds nothing is not a proof.
base: ../test_cases/paper_fig8_kobuki_acute.yaml
space:
  plant.latency: [0.1, 0.35]                          # s
  plant.smoother: [none, kobuki_core, turtlebot]      # each a third of the axis
  plant.wheel_radius_delta: [-0.0002, 0.0002]         # m, right minus left
  plant.wheel_lag: [0.0, 0.1]                         # s
  plant.gyro_scale_error: [0.0, 2.2]                  # x the published unit's curve
requirement: direction[1]                             # segment 1 left through waypoint 2's circle (margin: r - |xi1| there)
optimizer: cma
budget: 100
seed: 0
fidelity: mujoco-field
