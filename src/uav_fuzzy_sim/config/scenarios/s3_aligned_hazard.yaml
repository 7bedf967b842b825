name: s3_aligned_hazard
description: Three aligned obstacles whose safety boundaries overlap, and a waypoint placed inside that threat zone.
paper: "Section 4, scenario 3 (Fig. 18a): three obstacles aligned to overlap each other's threat zones; one waypoint in close proximity to the obstacles is aborted."
profile: agile
duration_s: 200
start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}
waypoints: [[10.0, 0.0], [17.5, 0.5], [35.0, 0.0], [50.0, 4.0]]
obstacles:
  - {name: square_1, shape: square, center: [20.0, -4.0], size_m: 3.0}
  - {name: triangle_1, shape: triangle, center: [20.0, 0.3], size_m: 3.5, rotation_deg: 30.0}
  - {name: circle_1, shape: circle, center: [20.0, 4.5], radius_m: 1.5}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: [1]
  collided: false
  min_separation_gt_m: 1.7
  notes: WP2 lies 1.4 m in front of triangle_1, inside the safety boundary; it is aborted and the group is passed as one.
