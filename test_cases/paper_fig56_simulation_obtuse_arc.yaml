# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# The paper's simulation of Figs. 5-6 (-102.37 deg corner, reverses with corner: none) with a corner strategy.
# Gains and speed not stated in the paper: k1 = 2, k2 = 2.84, v = 1 m/s as eq. (25) implies; 120 s so the Kobuki's 0.7 m/s arrives.
# controller.corner: arc: at each activation with a heading error above 45 deg the robot turns on an arc of radius switch_radius / 2 toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 1: the arc begins within r of the waypoint and swings out by at most its diameter r, so |xi1| <= 2 r; on mujoco-field 1.0 m: its odometry drifts over the 90 s run (seed 3 is 0.72 m off the true line on segment 1, before any turn) (measured at most 0.9831 m over the four levels, mujoco-field seeds 0-7). On mujoco-field the 1.0 m is the same 2 r, not a measurement: the nominal robot's seeds 0-7 come within 1.7 cm of it (the drift alone is not bounded by an argument).
# time_to_goal_max 66.4 s = path length 63.288 m / speed 1 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.12 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); on mujoco and mujoco-field 93.5 s, the Kobuki's wheels capping the speed at 0.7 m/s; measured kinematic 63.08 s, mujoco 90.06 s, mujoco-field 90.38 s (slowest seed).
name: paper_fig56_simulation_obtuse_arc
description: 'Figs. 5-6 of the paper with controller.corner arc: the second segment is followed forward
  to the goal.'
reference: Cardoso et al. 2021, Figs. 5-6
path:
- [0.0, 1.0]
- [25.0, 30.0]
- [40.0, 10.0]
initial_state: {x: 0.0, y: 1.0, heading: 0.785398163397}
controller: {k1: 2, k2: 2.84, speed: 1.0, switch_radius: 0.5, corner: arc}
duration: 120
# No mujoco-ideal: at 1 m/s the arc slows to 0.45 m/s and back, against the wheels' friction limit, and it lags
# kinematic by 2.2 cm at equal time, beyond the 2 cm tests/test_mujoco_plant.py holds mujoco-ideal to.
fidelity: [kinematic, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 1.0
  time_to_goal_max: 66.4
  per_fidelity:
    mujoco: {time_to_goal_max: 93.5}
    mujoco-field: {time_to_goal_max: 93.5, max_deviation: 1.0}
# Seeds 0-7 were measured (the bounds above); the suite runs seeds 0-1 to keep its time (a 60-90 s run,
# per seed and controller back-end).
plant: {seeds: 2}
