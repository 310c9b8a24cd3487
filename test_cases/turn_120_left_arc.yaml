# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# turn_120_left (reverses with corner: none, condition (32)) with a corner strategy.
# controller.corner: arc: at each activation with a heading error above 45 deg the robot turns on an arc of radius switch_radius / 2 toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.1: the arc begins within r of the waypoint and swings out by at most its diameter r, so |xi1| <= 2 r (measured at most 0.0433 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 18.3 s = path length 3.000 m / speed 0.2 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.29 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 15.56 s, mujoco-ideal 15.57 s, mujoco 15.62 s, mujoco-field 16.00 s (slowest seed).
name: turn_120_left_arc
description: 'One corner of 120 deg to the left with controller.corner arc: forward to the goal.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [0.75, 1.299038]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05, corner: arc}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 0.1
  time_to_goal_max: 18.3
plant: {seeds: 8}
