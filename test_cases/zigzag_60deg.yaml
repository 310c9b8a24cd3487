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
  max_deviation: 0.06
