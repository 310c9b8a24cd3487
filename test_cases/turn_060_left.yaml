# yaml-language-server: $schema=../harness/cases/schema/case.schema.json
name: turn_060_left
description: 'One corner turning 60 deg to the left: below 90 deg, condition (32) holds and the robot
  keeps its direction to the goal.'
path:
- [0.0, 0.0]
- [1.5, 0.0]
- [2.25, 1.299038]
initial_state: {x: 0.0, y: 0.0, heading: 0.0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 30
fidelity: [kinematic, mujoco-ideal, mujoco, mujoco-field]
expect:
  goal_reached: true
  directions: [forward, forward]
  # The switch happens on the first line r = 0.05 m before the corner, r sin(60 deg) = 0.0433 m off
  # the second line, from where the robot converges without overshoot (condition (22)): the bound is
  # that, plus 1 mm. Measured: 0.0433 (kinematic, mujoco-ideal), less on mujoco and mujoco-field.
  max_deviation: 0.0444
  waypoints: all
  stl:
    # The goal is the last waypoint's switch circle, r = controller.switch_radius = 0.05.
    # goal_distance alone is fooled by a path that ends near where it passes earlier: segments_left
    # (< 0.5: on the last segment, with a margin of 0.5 rather than 0) makes it the supervisor's goal.
    reaches_goal: "eventually ((segments_left < 0.5) and (goal_distance <= 0.05))"
    # The corner is cut inside the switch circle (r = 0.05), so the robot stays within r of the path.
    stays_near_path: "always (path_distance <= 0.05)"
    # A reversal runs backwards at about the speed (0.2 m/s); 0.01 m/s (5 % of it) tolerates the stop at the goal.
    no_reversal: "always (progress_rate >= -0.01)"
  per_fidelity:
    mujoco-field:
      stl:
        # mujoco-field's supervisor stops when its estimate (wheel odometry and gyro) enters the goal
        # circle; goal_distance is the true pose's, off by the estimate's drift over the 3 m path:
        # measured 0.0501 m on the nominal field robot (noise seed 0: the one run judged here), 0.1 mm
        # outside. 5 mm for that drift, from the published gyro, not from this run (its 0.47 deg after
        # half a lap of the square test is 8 mm over 1 m).
        reaches_goal: "eventually ((segments_left < 0.5) and (goal_distance <= 0.055))"
