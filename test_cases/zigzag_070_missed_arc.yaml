# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# zigzag_070_missed (0.3 m legs, 70 deg corners, 0.3 m/s, r = 0.05: waypoint 2 missed with corner: none) with a corner strategy.
# The turn at each corner puts the robot on the new leg within r of the line and 22.5 deg of its direction, so it reaches every circle.
# controller.corner: arc: at each activation with a heading error above 45 deg the robot turns on an arc of radius switch_radius / 2 toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.1: the arc begins within r of the waypoint and swings out by at most its diameter r, so |xi1| <= 2 r (measured at most 0.0508 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 21.6 s = path length 2.400 m / speed 0.3 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (12.63 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 12.01 s, mujoco-ideal 11.99 s, mujoco 12.11 s, mujoco-field 13.18 s (slowest seed).
name: zigzag_070_missed_arc
description: 'The zig-zag that the paper''s supervisor misses at waypoint 2, with controller.corner arc:
  every waypoint reached.'
path:
- [0.0, 0.0]
- [0.245746, 0.172073]
- [0.491492, 0.0]
- [0.737238, 0.172073]
- [0.982984, 0.0]
- [1.22873, 0.172073]
- [1.474476, 0.0]
- [1.720222, 0.172073]
- [1.965968, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.610865238198}
controller: {k1: 2, k2: 2.84, speed: 0.3, switch_radius: 0.05, corner: arc}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
plant: {seeds: 8}
expect:
  goal_reached: true
  directions: [forward, forward, forward, forward, forward, forward, forward, forward]
  max_deviation: 0.1
  time_to_goal_max: 21.6
