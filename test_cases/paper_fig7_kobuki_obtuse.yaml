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
# The other levels run the nominal robot once. Each robot runs on 2 noise seeds (robot i: seeds
# i and i + 8; the first is the seed it has alone): what varies run to run apart from what is not known.
plant: {uncertain: default, samples: 8, seeds_per_robot: 2}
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
      # The reversal is not certain across what the model does not know: of 128 plausible Kobukis
      # (`samples: 128`, the same design) 117 reverse (91.4 %); the 11 that do not all pass their
      # commands through a smoother with a latency of about 0.3 s or more (kobuki_core's from 0.298 s:
      # 9 of 42; TurtleBot's at 0.334 and 0.335 s: 2 of 43; without a smoother all 43 reverse) and then
      # go forward (6), stall (4) or miss waypoint 2 (1). What decides it is not resolved to one
      # parameter (`tfl-harness sensitivity`, docs/uncertainty.md): the latency, the smoother and the
      # wheel lag all act, their order not resolved (overlapping intervals wider than the indices);
      # only the latency stands out alone. So every criterion must hold on three quarters of the robots, not all:
      # 7 of the 8 shipped robots reverse (robot 7: kobuki_core, 0.345 s). max_deviation is over the
      # forward segments, so a robot that goes forward on segment 1 fails it too (120 of 128 hold it).
      # stl.reverses holds on all 128: a robot that turns back to forward still backs away at more
      # than 0.1 m/s while it turns; direction[1] is the criterion that says where it ends up.
      # Where the 0.75 comes from: the claim "on three quarters of plausible robots", set below the
      # 91 % of the 128-robot population, not from the 8 judged here; it holds on every box of
      # `tfl-harness ranges` (each range's edge moved by 25 %, the latency's to 0.45 s: 77 % at the
      # least); with kobuki_core's limiter alone it does not (73 % on the default box, 55 % at 0.45 s).
      sample_fraction: 0.75
      # A criterion holds on a robot when it holds on at least one of its 2 seeds ("with probability
      # >= 0.5"); the run states each criterion over robots and over the 16 runs, with intervals.
      seed_fraction: 0.5
