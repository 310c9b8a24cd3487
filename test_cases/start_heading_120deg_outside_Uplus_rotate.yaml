# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# start_heading_120deg_outside_Uplus (starts in U-, reverses with corner: none) with a corner strategy.
# controller.corner: rotate: at each activation with a heading error above 45 deg the robot stops and turns in place toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.05: the turn happens inside the switch circle, within r of the waypoint, so |xi1| <= r on the new segment, and the law started within rotate_until_deg of its rest heading does not grow it (measured at most 0.0315 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 23.3 s = path length 4.000 m / speed 0.2 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.29 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 21.00 s, mujoco-ideal 21.00 s, mujoco 21.04 s, mujoco-field 21.30 s (slowest seed).
name: start_heading_120deg_outside_Uplus_rotate
description: 'Started 120 deg off the line''s direction (in U-) with controller.corner rotate: it turns
  at the start and goes forward.'
path:
- [0.0, 0.0]
- [4.0, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 2.094395102393}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05, corner: rotate}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward]
  max_deviation: 0.05
  time_to_goal_max: 23.3
plant: {seeds: 8}
