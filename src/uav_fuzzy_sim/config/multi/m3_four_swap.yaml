name: m3_four_swap
description: Four equipped UAVs on a circle of radius 15 m swap places through its centre.
paper: "Beyond the paper. Every UAV runs the cascade with the reciprocity rule (resolution_sense cooperative)."
profile: agile
profile_overrides:
  guidance: {resolution_sense: cooperative}
duration_s: 90
vehicles:
  # Without avoidance all four reach the centre at t = 7.5 s.
  - {name: uav1, start: {x_m: 15.0000, y_m: 0.0000, psi_deg: -180.0, v_m_s: 2.0}, waypoints: [[-15.0000, -0.0000]]}
  - {name: uav2, start: {x_m: 0.0000, y_m: 15.0000, psi_deg: -90.0, v_m_s: 2.0}, waypoints: [[-0.0000, -15.0000]]}
  - {name: uav3, start: {x_m: -15.0000, y_m: 0.0000, psi_deg: 0.0, v_m_s: 2.0}, waypoints: [[15.0000, -0.0000]]}
  - {name: uav4, start: {x_m: -0.0000, y_m: -15.0000, psi_deg: 90.0, v_m_s: 2.0}, waypoints: [[0.0000, 15.0000]]}
expected:
  goal_reached: true
  collided: false
  min_separation_gt_m: 1.7
