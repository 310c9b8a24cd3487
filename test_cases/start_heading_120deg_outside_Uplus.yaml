# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: start_heading_120deg_outside_Uplus
description: 'Started on a straight line 120 deg off its direction: in U- (|e| > 90 deg), so the robot
  converges to the same line moving backwards and never reaches the goal.'
path:
- [0.0, 0.0]
- [4.0, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 2.094395102393}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: false
  directions: [reversed]
