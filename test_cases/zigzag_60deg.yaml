# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: zigzag_60deg
description: 'A zig-zag of eight 0.8 m legs at +-30 deg: every corner turns by 60 deg, alternately right
  and left; the robot stays on the path to the goal.'
path:
- [0.0, 0.0]
- [0.69282, 0.4]
- [1.385641, 0.0]
- [2.078461, 0.4]
- [2.771281, 0.0]
- [3.464102, 0.4]
- [4.156922, 0.0]
- [4.849742, 0.4]
- [5.542563, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.523598775598}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 60
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward, forward, forward, forward, forward, forward, forward]
  # At each switch the robot is within r = 0.05 m of the corner, so within r of the next leg's
  # line: the bound is r. A single settled corner would give r sin(60 deg) = 0.0433, but 0.8 m legs
  # at 0.2 m/s are shorter than the loop's settling (slow pole of s^2 + k2 s + V k1: 6.7 s, 1.3 m),
  # so the robot reaches each corner still off the line. Measured 0.0474-0.0480 on every level.
  max_deviation: 0.05
  waypoints: all
