name: s1_straight
description: Fairly straight multi-waypoint route with three static obstacles (square, triangle, circle) on it.
paper: "Section 4, scenario 1 (Fig. 17a): the UAV navigates through multiple waypoints in a fairly straight manner with three static obstacles."
profile: agile
duration_s: 150
start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}
waypoints: [[30.0, 0.0], [60.0, 2.0], [90.0, 0.0]]
obstacles:
  - {name: square_1, shape: square, center: [15.0, 0.5], size_m: 4.0}
  - {name: triangle_1, shape: triangle, center: [45.0, 1.5], size_m: 5.0}
  - {name: circle_1, shape: circle, center: [75.0, 0.5], radius_m: 2.0}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  notes: Each obstacle is avoided along its safe boundary and the UAV returns to the reference path.
