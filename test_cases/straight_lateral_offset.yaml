# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: straight_lateral_offset
description: 'A straight line started 0.5 m to its left, heading along it: with k2 > 2 sqrt(k1) the offset
  decays without overshoot, so |xi1| never exceeds the initial 0.5 m.'
path:
- [0.0, 0.0]
- [6.0, 0.0]
initial_state: {x: 0.0, y: 0.5, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.5, switch_radius: 0.1}
duration: 20
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward]
  # The start is 0.5 m off; MuJoCo's settling on the wheels adds 3e-7 m: 0.1 mm covers it.
  max_deviation: 0.5001
  stl:
    # With k2 > 2 sqrt(k1) the offset decays without overshoot: xi1 stays on the start's (left)
    # side. Measured: it ends 4.5-6.0 mm left of the line at the goal on every level; an overshoot
    # to the right fails (tests/test_verdicts.py runs the case with k2 breaking condition (22)).
    no_overshoot: "always (xi1 >= 0)"
