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
