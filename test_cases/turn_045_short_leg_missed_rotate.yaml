# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# turn_045_short_leg_missed (45 deg corner, 0.5 m leg, 0.5 m/s, r = 0.05: the goal is missed with corner: none) with a corner strategy.
# With Nav2's rotate_above_deg of 45 no turn starts here (the heading error at the switch is 45 deg at most) and the goal is still
# missed: the threshold is lowered to 20 deg (rotate_until_deg 10) so that the turn covers this corner.
# controller.corner: rotate: at each activation with a heading error above 20 deg the robot stops and turns in place toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 10 deg).
# max_deviation 0.05: the turn happens inside the switch circle, within r of the waypoint, so |xi1| <= r on the new segment, and the law started within rotate_until_deg of its rest heading does not grow it (measured at most 0.0349 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 6.6 s = path length 2.000 m / speed 0.5 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (1.56 s; turns above 20 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 4.53 s, mujoco-ideal 4.53 s, mujoco 4.57 s, mujoco-field 4.80 s (slowest seed).
name: turn_045_short_leg_missed_rotate
description: 'A 45 deg corner that the paper''s supervisor misses at speed, with controller.corner rotate
  and rotate_above_deg 20: the goal is reached.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.853553, 0.353553]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.5, switch_radius: 0.05, corner: rotate, rotate_above_deg: 20, rotate_until_deg: 10}
duration: 20
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
plant: {seeds: 8}
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 0.05
  time_to_goal_max: 6.6
