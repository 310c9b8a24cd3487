# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# max |xi1| on a forward segment after a switch is about switch_radius * sin(turn): 0.035 m at 45 deg.
name: paper_fig8_kobuki_acute
description: 'The paper''s Kobuki experiment with acute corners (45 deg, -30.96 deg): the robot stays
  on the path and reaches the goal.'
reference: Cardoso et al. 2021, Fig. 8
path:
- [0.0, 0.0]
- [1.0, 0.0]
- [2.0, 1.0]
- [3.0, 1.25]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
# mujoco-field: judged over 8 plausible Kobukis, the field model's default uncertainty
# (levels.FIELD_UNCERTAINTY, docs/uncertainty.md); the other levels run the nominal robot once.
plant: {uncertain: default, samples: 8}
expect:
  goal_reached: true
  directions: [forward, forward, forward]
  # The sharper corner (45 deg) switches r = 0.05 m before it, r sin(45 deg) = 0.0354 m off the next
  # segment; no overshoot (condition (22)); plus 1 mm. Measured 0.0354 (kinematic), 0.0323-0.0353 (MuJoCo).
  max_deviation: 0.0364
  waypoints: all
  stl:
    # The goal is the last waypoint's switch circle, r = controller.switch_radius = 0.05; within the 40 s run.
    # goal_distance alone is fooled by a path that ends near where it passes earlier: segments_left
    # (< 0.5: on the last segment, with a margin of 0.5 rather than 0) makes it the supervisor's goal.
    reaches_goal: "eventually ((segments_left < 0.5) and (goal_distance <= 0.05))"
    # Both corners (45 and -31 deg) are cut inside their switch circles (r = 0.05), so within r of the path.
    stays_near_path: "always (path_distance <= 0.05)"
    # A reversal runs backwards at about the speed (0.2 m/s); 0.01 m/s (5 % of it) tolerates the stop at the goal.
    no_reversal: "always (progress_rate >= -0.01)"
  per_fidelity:
    mujoco-field:
      # Judged on every robot: the paper's qualitative claims, whose bounds hold on any robot by their
      # definitions above (the supervisor's goal, each segment forward, every waypoint entered, no
      # backing away at more than 5 % of the speed). Every one of 64 plausible Kobukis (`samples: 64`)
      # meets them, so must each of the 8 here; not every robot of the box does: 3 of the 896 runs of a
      # Sobol' design miss waypoint 2, all with kobuki_core's limiter, a latency of 0.34 s or more and
      # a wheel lag of 0.09 s or more (falsification/robot_fig8_waypoint_2.yaml; docs/uncertainty.md).
      # Not judged here: the millimetre bounds above. They are the paper's geometry for a robot that
      # turns when it switches and knows where it is (judged on mujoco, the robot as it comes), and no
      # bound for the plausible robots comes from anything but their own runs: a smoother rounds the
      # 45 deg corner, the latency delays it, the supervisor stops on its drifting estimate. So their
      # share of the robots is reported, not asserted: `run` judges every robot by them and prints
      # the share (JSON `reported`); `tfl-harness ranges paper_fig8_kobuki_acute --expect-of mujoco`
      # judges the robots of boxes with moved edges by them.
      # Over its 64 robots every nominal bound at once holds on 10 (all without a smoother),
      # max_deviation <= 0.0364 on 16, path_distance <= 0.05 on 21 and the true goal_distance <= 0.05
      # when the supervisor stops on 28 (docs/uncertainty.md has the table, per smoother). What is
      # judged here rests on the latency's high edge: with it at 0.45 s, 53 of 64 reach the goal.
      max_deviation: null
      stl:
        reaches_goal: null
        stays_near_path: null
