# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_045_short_leg_missed
description: 'A single 45 deg left corner, far below 90 deg, with a 0.5 m outgoing leg, at 0.5 m/s and
  r = 0.05 m: the robot turns forward onto the second segment as condition (32) predicts, but drifts
  outward while its heading turns (fast pole of s^2 + k2 s + V k1: 0.41 s, 20 cm of travel at 0.5 m/s)
  and does not come back onto the line within 0.5 m (slow pole: 2.4 s, 1.2 m of travel): it passes
  beside the goal circle. The measured frontier (README, campaigns/missed_frontier.yaml): on this leg
  at 0.5 m/s every turn from 29 deg misses.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.853553, 0.353553]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.5, switch_radius: 0.05}
duration: 20
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
# Missed on every seed 0-7 (closest approach 0.0669-0.0677 m); each run stops at 4.3 s.
plant: {seeds: 8}
expect:
  goal_reached: false
  # Closest approach to the goal: 0.0738 m (kinematic), 0.0744 (mujoco-ideal), 0.0763 (mujoco),
  # 0.067-0.068 (mujoco-field): missed by 1.7-2.6 cm on every level.
  directions: [forward, missed]
  waypoints: 1
