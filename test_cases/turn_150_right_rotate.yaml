# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# turn_150_right (reverses with corner: none, condition (32)) with a corner strategy.
# controller.corner: rotate: at each activation with a heading error above 45 deg the robot stops and turns in place toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.05: the turn happens inside the switch circle, within r of the waypoint, so |xi1| <= r on the new segment, and the law started within rotate_until_deg of its rest heading does not grow it (measured at most 0.0260 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 18.6 s = path length 3.000 m / speed 0.2 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.58 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 15.81 s, mujoco-ideal 15.82 s, mujoco 15.88 s, mujoco-field 16.30 s (slowest seed).
name: turn_150_right_rotate
description: 'One corner of 150 deg to the right with controller.corner rotate: forward to the goal.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [0.200962, -0.75]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05, corner: rotate}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 0.05
  time_to_goal_max: 18.6
plant: {seeds: 8}
