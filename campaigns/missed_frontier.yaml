# yaml-language-server: $schema=../harness/campaign/schema/campaign.schema.json
name: missed_frontier
description: >-
  Condition (32) is necessary, not sufficient: below 90 deg the robot turns forward onto the
  new segment, but on a short outgoing leg it may not settle onto the line before the leg's end
  and pass beside the last switch circle (missed). Turn angle against speed and outgoing leg,
  at the Kobuki's switch radius (0.05 m); README "Condition (32) is not enough" tabulates the
  smallest turn that misses.
base: ../test_cases/turn_085_left.yaml   # gains k1 = 2, k2 = 2.84 (the paper's), 30 s, saturated at 180 deg/s
path:
  # 1.5 m in (the robot is settled on the first line at the switch), the outgoing leg swept
  corner: {turn_deg: 45, leg_in: 1.5, leg_out: 0.5}
axes:
  path.corner.turn_deg: {linspace: [1, 89, 89]}             # every 1 deg below 90
  controller.speed: {values: [0.1, 0.2, 0.3, 0.5, 0.7, 1.0]} # m/s
  path.corner.leg_out: {values: [0.3, 0.5, 1.0]}             # m
  controller.switch_radius: {values: [0.05]}                 # m: the Kobuki's (Fig. 7-8)
sample: grid
fidelity: [kinematic]
controller: python
