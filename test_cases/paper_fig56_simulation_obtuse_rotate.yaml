# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# The paper's simulation of Figs. 5-6 (-102.37 deg corner, reverses with corner: none) with a corner strategy.
# Gains and speed not stated in the paper: k1 = 2, k2 = 2.84, v = 1 m/s as eq. (25) implies; 120 s so the Kobuki's 0.7 m/s arrives.
# controller.corner: rotate: at each activation with a heading error above 45 deg the robot stops and turns in place toward the law's rest heading (1.8 rad/s, 3.2 rad/s^2, until 22.5 deg).
# max_deviation 0.5: the turn happens inside the switch circle, within r of the waypoint, so |xi1| <= r on the new segment, and the law started within rotate_until_deg of its rest heading does not grow it; on mujoco-field 1.0 m: its odometry drifts over the 90 s run (seed 3 is 0.72 m off the true line on segment 1, before any turn) (measured at most 0.9859 m over the four levels, mujoco-field seeds 0-7). The 1.0 m is not derived: the nominal robot's worst over its noise seeds 0-7 rounded up (this file judges seeds 0-1 of them), a regression bound.
# time_to_goal_max 66.4 s = path length 63.288 m / speed 1 m/s + each turn at 1.8 rad/s plus two ramps of 1.8 / 3.2 s (2.12 s; turns above 45 deg) + 1 s for the levels' lag (mujoco-field arrives up to 0.6 s later, README); on mujoco and mujoco-field 93.5 s, the Kobuki's wheels capping the speed at 0.7 m/s; measured kinematic 63.14 s, mujoco-ideal 63.16 s, mujoco 90.24 s, mujoco-field 90.62 s (slowest seed).
name: paper_fig56_simulation_obtuse_rotate
description: 'Figs. 5-6 of the paper with controller.corner rotate: the second segment is followed forward
  to the goal.'
reference: Cardoso et al. 2021, Figs. 5-6
path:
- [0.0, 1.0]
- [25.0, 30.0]
- [40.0, 10.0]
initial_state: {x: 0.0, y: 1.0, heading: 0.785398163397}
controller: {k1: 2, k2: 2.84, speed: 1.0, switch_radius: 0.5, corner: rotate}
duration: 120
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 0.5
  time_to_goal_max: 66.4
  per_fidelity:
    mujoco: {time_to_goal_max: 93.5}
    mujoco-field: {time_to_goal_max: 93.5, max_deviation: 1.0}
# Seeds 0-7 were measured (the bounds above); the suite runs seeds 0-1 to keep its time (a 60-90 s run,
# per seed and controller back-end).
plant: {seeds: 2}
