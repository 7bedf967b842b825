name: s4_local_minimum
description: A concave cluster of obstacles opening toward the UAV with the waypoint behind it (a local minimum).
paper: "Section 4, scenario 4 (Fig. 18b): the UAV is caught in a local minimum; it breaks through the cluster without collision, but the minimum separation is not kept."
profile: agile
duration_s: 200
start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}
waypoints: [[40.0, 0.0]]
obstacles:
  - {name: square_back, shape: square, center: [22.0, 0.0], size_m: 4.0}
  # The gaps between square_back and the side squares are 2.2 m, less than 2 r_a = 3.4 m:
  # a path through them cannot keep r_a from both sides.
  - {name: square_upper, shape: square, center: [17.5, 5.5], size_m: 3.0}
  - {name: square_lower, shape: square, center: [17.5, -5.5], size_m: 3.0}
expected:
  goal_reached: true
  collided: false
  # start, waypoint and cluster are symmetric about y = 0: either way round is the same flight
  mirror_symmetric_about_x_axis: true
  notes: The paper reports that the minimum separation is violated here; we report what happens and assert only no collision.
