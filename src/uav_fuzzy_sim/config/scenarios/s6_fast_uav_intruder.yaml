name: s6_fast_uav_intruder
description: A fast UAV (2 m/s cruise) northbound; an intruder crossing from west to east at 1.5 m/s on a collision course.
paper: "Section 4, scenario 6 (Fig. 19b): v_u > v_a triggers the clockwise resolution, which avoids the intruder."
profile: agile
duration_s: 120
start: {x_m: 0.0, y_m: 0.0, psi_deg: 90.0, v_m_s: 2.0}
waypoints: [[0.0, 30.0], [0.0, 45.0]]
intruders:
  # Without avoidance both reach (0, 14) at t = 7 s.
  - {name: intruder_1, position: [-10.5, 14.0], velocity: [1.5, 0.0], radius_m: 0.5}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  resolution_direction: cw
  notes: The faster UAV turns right and passes ahead of the intruder.
