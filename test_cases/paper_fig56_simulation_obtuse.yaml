# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
# Gains and speed are not stated in the paper: k1 = 2, k2 = 2.84 as in its Kobuki runs, v = 1 m/s as eq. (25) implies.
name: paper_fig56_simulation_obtuse
description: 'The paper''s simulation: the second segment turns by -102.37 deg, beyond 90 deg, so the
  robot converges to the other domain of attraction and moves backwards along it.'
reference: Cardoso et al. 2021, Figs. 5-6
path:
- [0.0, 1.0]
- [25.0, 30.0]
- [40.0, 10.0]
initial_state: {x: 0.0, y: 1.0, heading: 0.785398163397}
controller: {k1: 2, k2: 2.84, speed: 1.0, switch_radius: 0.5}
duration: 80
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: false
  directions: [forward, reversed]
  # Over the first segment (the forward one): the start is on it, 4.2 deg off its direction.
  # Not derived: measured 0.0190 (kinematic), 0.0196-0.0287 (MuJoCo levels); bound that plus 1 cm
  # (the nominal robot's runs, the ones judged: a regression bound).
  max_deviation: 0.039
  waypoints: 1
  per_fidelity:
    mujoco-field:
      # Measured 0.0565 on the nominal field robot (the level's own values, noise seed 0: the one run
      # judged here; 0.0203 on mujoco): the gyro's published scale error is largest at the slow turn
      # rates that correct the start's 4.2 deg (2.3 deg per revolution at 20 deg/s), so the heading
      # estimate lags and the robot settles on the line later. Not derived: the nominal robot's own run
      # plus 1 cm, a regression bound.
      max_deviation: 0.067
