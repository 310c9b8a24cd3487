# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# start_heading_120deg_outside_Uplus (starts in U-, reverses with corner: none) with a corner strategy.
# controller.corner: arc: at each activation with a heading error above 45 deg the robot turns on an arc of radius switch_radius / 2 toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.1: the arc begins within r of the waypoint and swings out by at most its diameter r, so |xi1| <= 2 r (measured at most 0.0545 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 23.3 s = path length 4.000 m / speed 0.2 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.29 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 20.95 s, mujoco-ideal 20.95 s, mujoco 21.00 s, mujoco-field 21.20 s (slowest seed).
name: start_heading_120deg_outside_Uplus_arc
description: 'Started 120 deg off the line''s direction (in U-) with controller.corner arc: it turns at
  the start and goes forward.'
path:
- [0.0, 0.0]
- [4.0, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 2.094395102393}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05, corner: arc}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward]
  max_deviation: 0.1
  time_to_goal_max: 23.3
plant: {seeds: 8}
