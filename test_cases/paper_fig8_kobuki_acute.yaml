# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# max |xi1| on a forward segment after a switch is about switch_radius * sin(turn): 0.035 m at 45 deg.
name: paper_fig8_kobuki_acute
description: 'The paper''s Kobuki experiment with acute corners (45 deg, -30.96 deg): the robot stays
  on the path and reaches the goal.'
reference: Cardoso et al. 2021, Fig. 8
path:
- [0.0, 0.0]
- [1.0, 0.0]
- [2.0, 1.0]
- [3.0, 1.25]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward, forward]
  max_deviation: 0.05
