# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# Speed and switch radius are not stated in the paper: 0.2 m/s and 0.05 m chosen (see shared notes).
name: paper_fig7_kobuki_obtuse
description: 'The paper''s Kobuki experiment with an obtuse corner (92.86 deg): the robot reverses on
  the second segment (''another attraction domain'').'
reference: Cardoso et al. 2021, Fig. 7
path:
- [0.0, 0.0]
- [0.5, 0.0]
- [0.45, 1.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: false
  directions: [forward, reversed]
  max_deviation: 0.1
