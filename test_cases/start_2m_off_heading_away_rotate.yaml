# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# Started 2 m off a straight line (beyond k2/k1 = 1.42 m), heading away from it: with corner: none every level reverses
# (README, 'Far from the path'). The turn must not fight the saturated law's 90-deg approach: tests/test_corner.py counts the turns.
# controller.corner: rotate: at each activation with a heading error above 45 deg the robot stops and turns in place toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 2.01: the turn happens inside the switch circle, within r of the waypoint, so |xi1| <= r on the new segment, and the law started within rotate_until_deg of its rest heading does not grow it: here the start's 2 m offset instead plus 1 cm for the MuJoCo wheels' slip while turning in place (measured at most 2.0002 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 67.1 s = path length 12.828 m (with an approach of at most 2.828 m) / speed 0.2 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.00 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 56.52 s, mujoco 56.74 s, mujoco-field 57.16 s (slowest seed).
path:
- [0.0, 0.0]
- [10.0, 0.0]
initial_state: {x: 0.0, y: 2.0, heading: 1.570796326795}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05, corner: rotate}
duration: 70
name: start_2m_off_heading_away_rotate
description: 'Started 2 m off the line heading away from it, with controller.corner rotate: it turns toward
  the line at the start, and once more at most when the law leaves its 90 deg boundary into U-.'
# Seeds 0-7 were measured (the bounds above); the suite runs seeds 0-1 to keep its time (a 60-90 s run,
# per seed and controller back-end).
plant: {seeds: 2}
# No mujoco-ideal: the law leaves its 90-deg boundary on the side the last sample happened to be on (README,
# 'Far from the path'), so a 1e-10 difference changes when the second turn comes: 17 cm from kinematic at equal
# time (rotate), beyond the 2 cm tests/test_mujoco_plant.py holds mujoco-ideal to; the outcome is the same.
fidelity: [kinematic, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward]
  max_deviation: 2.01
  time_to_goal_max: 67.1
