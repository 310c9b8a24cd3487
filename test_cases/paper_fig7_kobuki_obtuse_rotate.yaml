# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# The paper's Kobuki run of Fig. 7 (92.86 deg corner, which reverses with corner: none) with a corner strategy.
# Speed and switch radius are not stated in the paper: 0.2 m/s and 0.05 m chosen (see shared notes).
# controller.corner: rotate: at each activation with a heading error above 45 deg the robot stops and turns in place toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.05: the turn happens inside the switch circle, within r of the waypoint, so |xi1| <= r on the new segment, and the law started within rotate_until_deg of its rest heading does not grow it (measured at most 0.0499 m over the four levels, mujoco-field seeds 0-7).
# time_to_goal_max 10.5 s = path length 1.501 m / speed 0.2 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.03 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); measured kinematic 7.97 s, mujoco-ideal 7.97 s, mujoco 8.02 s, mujoco-field 8.34 s (slowest seed).
name: paper_fig7_kobuki_obtuse_rotate
description: 'Fig. 7 of the paper with controller.corner rotate: the obtuse corner that reverses with
  the paper''s supervisor is followed to the goal.'
reference: Cardoso et al. 2021, Fig. 7
path:
- [0.0, 0.0]
- [0.5, 0.0]
- [0.45, 1.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05, corner: rotate}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 0.05
  time_to_goal_max: 10.5
plant: {seeds: 8}
