# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_150_left
description: 'One corner turning 150 deg to the left: above 90 deg, condition (32) fails at the switch
  and the robot reverses along the second segment.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [0.200962, 0.75]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: false
  directions: [forward, reversed]
