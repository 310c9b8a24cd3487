# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# The missed-waypoint zig-zag (issue 7): 0.3 m legs, +-70 deg turns, 0.3 m/s, r = 0.05. With corner: none the robot passes waypoint 2
# outside its switch circle and drives on along the extended line (segments 3-10 never reached). The turn at each corner puts it on
# the new leg within r of the line and 22.5 deg of its direction, so it reaches every circle.
# controller.corner: rotate: at each activation with a heading error above 45 deg the robot stops and turns in place toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.05: the turn happens inside the switch circle, within r of the waypoint, so |xi1| <= r on the new segment, and the law started within 22.5 deg of its rest heading does not grow it (measured at most 0.0492 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 27.2 s = path length 3.000 m / speed 0.3 m/s + each turn above 45 deg at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (16.23 s) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 15.75 s, mujoco-ideal 15.72 s, mujoco 15.91 s, mujoco-field 19.86 s (slowest seed).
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
controller: {k1: 2, k2: 2.84, speed: 0.3, switch_radius: 0.05, corner: rotate}
duration: 40
name: zigzag_70deg_missed_rotate
description: 'A zig-zag that the paper''s supervisor misses at its second waypoint, with controller.corner
  rotate: every waypoint reached.'
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward, forward, forward, forward, forward, forward, forward, forward, forward]
  max_deviation: 0.05
  time_to_goal_max: 27.2
