# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: start_heading_60deg_inside_Uplus
description: 'Started on a straight line but 60 deg off its direction: inside U+ (|e| < 90 deg), so the
  robot converges to the line moving forward.'
path:
- [0.0, 0.0]
- [4.0, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 1.047197551197}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward]
  # Not derived (the saturated law turns at 180 deg/s while it drifts off): measured 0.0555 (kinematic,
  # mujoco-ideal), 0.0524 (mujoco), 0.0351 (mujoco-field: the latency); the bound is that plus 5 mm
  # (the nominal robot's runs, the ones judged: a regression bound).
  max_deviation: 0.061
