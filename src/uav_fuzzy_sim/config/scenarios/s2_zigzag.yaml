name: s2_zigzag
description: Zigzag route; three static obstacles placed between the waypoints, one of them blocking three legs.
paper: "Section 4, scenario 2 (Fig. 17b): zigzag waypoints with three static obstacles in between; the same obstacle blocks between three waypoints."
profile: agile
duration_s: 200
start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}
waypoints: [[20.0, 16.0], [28.0, -4.0], [40.0, 18.0], [60.0, 0.0]]
obstacles:
  - {name: square_1, shape: square, center: [10.0, 8.0], size_m: 4.0, rotation_deg: 20.0}
  - {name: circle_1, shape: circle, center: [26.0, 8.0], radius_m: 2.5}
  - {name: triangle_1, shape: triangle, center: [50.0, 9.0], size_m: 5.0}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  notes: circle_1 lies between WP1, WP2 and WP3 and is passed on three legs.
