# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# turn_045_short_leg_missed (45 deg corner, 0.5 m leg, 0.5 m/s, r = 0.05: the goal is missed with corner: none) with a corner strategy.
# With Nav2's rotate_above_deg of 45 no turn starts here (the heading error at the switch is 45 deg at most) and the goal is still
# missed: the threshold is lowered to 20 deg (rotate_until_deg 10) so that the turn covers this corner.
# controller.corner: arc: at each activation with a heading error above 20 deg the robot turns on an arc of radius switch_radius / 2 toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 10 deg).
# max_deviation 0.1: the arc begins within r of the waypoint and swings out by at most its diameter r, so |xi1| <= 2 r (measured at most 0.0349 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 6.6 s = path length 2.000 m / speed 0.5 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (1.56 s; turns above 20 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 4.51 s, mujoco-ideal 4.51 s, mujoco 4.55 s, mujoco-field 4.78 s (slowest seed).
name: turn_045_short_leg_missed_arc
description: 'A 45 deg corner that the paper''s supervisor misses at speed, with controller.corner arc
  and rotate_above_deg 20: the goal is reached.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.853553, 0.353553]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.5, switch_radius: 0.05, corner: arc, rotate_above_deg: 20, rotate_until_deg: 10}
duration: 20
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
plant: {seeds: 8}
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 0.1
  time_to_goal_max: 6.6
