# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# Speed and switch radius are not stated in the paper: 0.2 m/s and 0.05 m chosen (see shared notes).
name: paper_fig7_kobuki_obtuse
description: 'The paper''s Kobuki experiment with an obtuse corner (92.86 deg): the robot reverses on
  the second segment (''another attraction domain'').'
reference: Cardoso et al. 2021, Fig. 7
path:
- [0.0, 0.0]
- [0.5, 0.0]
- [0.45, 1.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
# mujoco-field: judged over plausible Kobukis, not one robot. What is not published of the robot
# (latency 0.1-0.35 s, smoother none / kobuki_core / turtlebot, wheel radii +-0.2 mm apart, wheel lag
# 0-0.1 s, gyro scale error 0-2.2 x the published unit: levels.FIELD_UNCERTAINTY, docs/uncertainty.md)
# is drawn for 8 robots (a small population: the suite runs it with three controller back-ends).
# The other levels run the nominal robot once.
plant: {uncertain: default, samples: 8}
expect:
  goal_reached: false
  directions: [forward, reversed]
  # Over the first segment (the forward one): the start is on it, heading along it, so it stays
  # on it; 1 mm covers mujoco-field's odometry (measured 0.1 mm; 0 on the other levels). The
  # reversal is the second direction's criterion; waypoint 2 is never entered.
  max_deviation: 0.001
  waypoints: 1
  stl:
    # The goal circle (r = controller.switch_radius = 0.05) is never entered: the paper's Fig. 7.
    misses_goal: "always (goal_distance > 0.05)"
    # On segment 1 the robot backs away at more than half the speed (0.2 m/s): a reversal, not a stall.
    # (active_segment is an index: > 0.5 reads "segment 1 or later" with a margin of 0.5 rather than 0.)
    reverses: "eventually ((active_segment > 0.5) and (progress_rate <= -0.1))"
  per_fidelity:
    mujoco-field:
      # The reversal is not certain across what the model does not know: of 64 plausible Kobukis
      # (`samples: 64`, the same design) 56 reverse (87.5 %); the 8 that do not all pass their commands
      # through a smoother with a latency of 0.30 s or more (kobuki_core from 0.298 s: 6 of 22; turtlebot
      # from 0.334 s: 2 of 21; without a smoother all 21 reverse) and then go forward (5), stall (2) or
      # miss waypoint 2 (1). Latency and smoother decide it (docs/uncertainty.md: the sensitivity).
      # So every criterion must hold on three quarters of the robots, not all: measured 7 of the 8
      # shipped robots reverse (robot 7: kobuki_core, 0.345 s). max_deviation is over the forward
      # segments, so a robot that goes forward on segment 1 fails it too (59 of 64 hold it).
      # stl.reverses holds on all 64: a robot that turns back to forward still backs away at more
      # than 0.1 m/s while it turns; direction[1] is the criterion that says where it ends up.
      sample_fraction: 0.75
