# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: heading_offset
description: >-
  A straight 10 m line started beside it: start heading against lateral offset. Condition (32)
  splits the start headings into U+ (within 90 deg of the line: forward) and U- (beyond:
  reversed); far from the line (|y| > k2/k1 = 1.42 m) the saturated law meets the singularity
  at e = -+90 deg and the outcome is no longer the prediction.
base:
  name: heading_offset
  description: straight line along +x from the origin, the robot started at (0, y) with a heading
  path: [[0.0, 0.0], [10.0, 0.0]]
  initial_state: {x: 0.0, y: 0.0, heading: 0.0}
  # the paper's gains, the Kobuki's speed and switch radius (as the shipped Kobuki cases)
  controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
  duration: 80            # s: 10 m at 0.2 m/s is 50 s; the rest for the approach from 3 m off
  fidelity: [kinematic]
  expect: {}
axes:
  initial_state.heading: {linspace: [-3.141592653589793, 3.141592653589793, 73]}   # every 5 deg
  initial_state.y: {linspace: [-3.0, 3.0, 49]}                                     # every 0.125 m
sample: grid
fidelity: [kinematic]
controller: python
