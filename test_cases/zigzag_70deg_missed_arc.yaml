# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# The missed-waypoint zig-zag (issue 7): 0.3 m legs, +-70 deg turns, 0.3 m/s, r = 0.05. With corner: none the robot passes waypoint 2
# outside its switch circle and drives on along the extended line (segments 3-10 never reached). The turn at each corner puts it on
# the new leg within r of the line and 22.5 deg of its direction, so it reaches every circle.
# controller.corner: arc: at each activation with a heading error above 45 deg the robot turns on an arc of radius switch_radius / 2 toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.1: the arc begins within r of the waypoint and swings out by at most its diameter r, so |xi1| <= 2 r (measured at most 0.0545 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 27.2 s = path length 3.000 m / speed 0.3 m/s + each turn above 45 deg at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (16.23 s) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 15.21 s, mujoco-ideal 15.18 s, mujoco 15.33 s, mujoco-field 19.20 s (slowest seed).
path:
- [0.0, 0.0]
- [0.3, 0.0]
- [0.402606, 0.281908]
- [0.702606, 0.281908]
- [0.805212, 0.563816]
- [1.105212, 0.563816]
- [1.207818, 0.845724]
- [1.507818, 0.845724]
- [1.610424, 1.127632]
- [1.910424, 1.127632]
- [2.01303, 1.40954]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.3, switch_radius: 0.05, corner: arc}
duration: 40
name: zigzag_70deg_missed_arc
description: 'A zig-zag that the paper''s supervisor misses at its second waypoint, with controller.corner
  arc: every waypoint reached.'
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward, forward, forward, forward, forward, forward, forward, forward, forward]
  max_deviation: 0.1
  time_to_goal_max: 27.2
