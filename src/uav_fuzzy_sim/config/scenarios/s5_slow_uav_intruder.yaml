name: s5_slow_uav_intruder
description: A slow UAV (1 m/s cruise) northbound; an intruder crossing from west to east at 1.5 m/s on a collision course.
paper: "Section 4, scenario 5 (Fig. 19a): v_u < v_a, the anticlockwise resolution resolves the conflict."
profile: agile
profile_overrides:
  guidance: {cruise_speed_m_s: 1.0}
duration_s: 120
start: {x_m: 0.0, y_m: 0.0, psi_deg: 90.0, v_m_s: 1.0}
waypoints: [[0.0, 30.0], [0.0, 45.0]]
intruders:
  # Without avoidance both reach (0, 14) at t = 14 s.
  - {name: intruder_1, position: [-21.0, 14.0], velocity: [1.5, 0.0], radius_m: 0.5}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  resolution_direction: acw
  notes: The slower UAV turns left and passes behind the intruder.
