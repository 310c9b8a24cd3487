# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: long_path_60_waypoints
description: 'A long winding path of 60 waypoints (59 segments, turns up to about 20 deg) sampled from
  a sine: the supervisor switches 58 times and the robot reaches the goal.'
path:
- [0.0, 0.0]
- [0.25, 0.205739]
- [0.5, 0.386531]
- [0.75, 0.520454]
- [1.0, 0.59127]
- [1.25, 0.590392]
- [1.5, 0.517926]
- [1.75, 0.382659]
- [2.0, 0.200993]
- [2.25, -0.005044]
- [2.5, -0.21047]
- [2.75, -0.390375]
- [3.0, -0.522945]
- [3.25, -0.592106]
- [3.5, -0.589472]
- [3.75, -0.515361]
- [4.0, -0.37876]
- [4.25, -0.196233]
- [4.5, 0.010088]
- [4.75, 0.215186]
- [5.0, 0.394192]
- [5.25, 0.5254]
- [5.5, 0.592901]
- [5.75, 0.58851]
- [6.0, 0.512759]
- [6.25, 0.374834]
- [6.5, 0.191459]
- [6.75, -0.015132]
- [7.0, -0.219887]
- [7.25, -0.397981]
- [7.5, -0.527817]
- [7.75, -0.593654]
- [8.0, -0.587507]
- [8.25, -0.510122]
- [8.5, -0.370882]
- [8.75, -0.186672]
- [9.0, 0.020174]
- [9.25, 0.224573]
- [9.5, 0.401742]
- [9.75, 0.530198]
- [10.0, 0.594364]
- [10.25, 0.586462]
- [10.5, 0.507448]
- [10.75, 0.366904]
- [11.0, 0.181871]
- [11.25, -0.025215]
- [11.5, -0.229243]
- [11.75, -0.405474]
- [12.0, -0.53254]
- [12.25, -0.595033]
- [12.5, -0.585376]
- [12.75, -0.504739]
- [13.0, -0.3629]
- [13.25, -0.177058]
- [13.5, 0.030254]
- [13.75, 0.233896]
- [14.0, 0.409178]
- [14.25, 0.534845]
- [14.5, 0.59566]
- [14.75, 0.584248]
initial_state: {x: 0.0, y: 0.0, heading: 0.688581857099}
controller: {k1: 2, k2: 2.84, speed: 0.3, switch_radius: 0.05}
duration: 120
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward, forward, forward, forward, forward, forward, forward, forward, forward,
    forward, forward, forward, forward, forward, forward, forward, forward, forward, forward, forward,
    forward, forward, forward, forward, forward, forward, forward, forward, forward, forward, forward,
    forward, forward, forward, forward, forward, forward, forward, forward, forward, forward, forward,
    forward, forward, forward, forward, forward, forward, forward, forward, forward, forward, forward,
    forward, forward, forward, forward, forward]
  # Not derived: on 0.25 m legs at 0.3 m/s the robot does not settle between switches, so the
  # r sin(turn) bound of a single corner does not apply. Measured 0.0529 (kinematic), 0.0519-0.0531
  # (MuJoCo levels); the bound is that plus 5 mm: the nominal robot's runs, the ones judged, so a
  # regression bound (it says the model has not changed, not that the paper's claim holds).
  max_deviation: 0.058
  # Every circle entered, but waypoint 8 only just: r - |xi1| at its switch is 0.45 mm on
  # kinematic, 0.28 mm on mujoco-ideal, 0.86 mm on mujoco, 3.4 mm on mujoco-field (the margin
  # of direction[7]). The case lies on the frontier of "Condition (32) is not enough": 0.25 m legs
  # at 0.3 m/s; at 0.32 m/s (kinematic, measured) it misses waypoint 7 and stops there.
  waypoints: all
  per_fidelity:
    mujoco-field:
      # Measured 0.0671 on the nominal field robot (the level's own values: 0.2 s dead time, no
      # smoother, the published gyro; noise seed 0; 0.0525 on mujoco): the gyro's published rate-dependent
      # scale error (it under-reports slow turns by up to 2.3 deg per revolution) leaves the heading
      # estimate behind the robot's through 59 corners, and the law steers the estimate, not the robot,
      # onto each line. Not derived: the nominal robot's own run (the one run judged here) plus 5 mm, a
      # regression bound (it says the model has not changed, not that the paper's claim holds).
      max_deviation: 0.072
