# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_085_left
description: 'One corner turning 85 deg to the left: below 90 deg, condition (32) holds and the robot
  keeps its direction to the goal.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [1.630734, 1.494292]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  max_deviation: 0.06
