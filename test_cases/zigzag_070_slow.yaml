# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: zigzag_070_slow
description: 'The counterpart of zigzag_070_missed: the same zig-zag (0.3 m legs, 70 deg corners,
  r = 0.05 m) at 0.1 m/s. The distance the slow pole needs to bring the robot back onto a line hardly
  depends on the speed (about k2/k1 = 1.4 m), but the offset it carries out of each corner does: it
  drifts while its heading turns (fast pole 0.36-0.38 s: 4 cm of travel at 0.1 m/s, 11 cm at 0.3 m/s).
  Measured: at 0.1 and 0.15 m/s every circle is entered with 4 cm to spare, at 0.2 m/s with 1 mm,
  at 0.3 m/s waypoint 2 is missed.'
path:
- [0.0, 0.0]
- [0.245746, 0.172073]
- [0.491492, 0.0]
- [0.737238, 0.172073]
- [0.982984, 0.0]
- [1.22873, 0.172073]
- [1.474476, 0.0]
- [1.720222, 0.172073]
- [1.965968, 0.0]
initial_state: {x: 0.0, y: 0.0, heading: 0.610865238198}   # along the first leg (35 deg)
controller: {k1: 2, k2: 2.84, speed: 0.1, switch_radius: 0.05}
duration: 40
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward, forward, forward, forward, forward, forward, forward]
  # Every circle entered with room: the smallest direction margin (r - |xi1| at a switch) is
  # 0.042 m on kinematic, 0.041 on mujoco-field (measured over seeds 0-7; this file runs seed 0).
  waypoints: all
  # Not derived (the legs are too short to settle): measured 0.0460 (kinematic), 0.0470
  # (mujoco-ideal), 0.0461 (mujoco), up to 0.0525 (mujoco-field over seeds 0-7, the odometry's
  # error adds to the true pose's); the bound is that plus 5 mm (the nominal robot's runs, the ones
  # judged: a regression bound).
  max_deviation: 0.058
