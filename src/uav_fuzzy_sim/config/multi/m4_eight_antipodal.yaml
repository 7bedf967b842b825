name: m4_eight_antipodal
description: Eight equipped UAVs on a circle of radius 20 m swap antipodal positions (the classic reciprocal-avoidance test).
paper: "Beyond the paper. Every UAV runs the cascade with the reciprocity rule (resolution_sense cooperative)."
profile: agile
profile_overrides:
  guidance: {resolution_sense: cooperative}
duration_s: 120
vehicles:
  # Without avoidance all eight reach the centre at t = 10 s.
  - {name: uav1, start: {x_m: 20.0000, y_m: 0.0000, psi_deg: -180.0, v_m_s: 2.0}, waypoints: [[-20.0000, -0.0000]]}
  - {name: uav2, start: {x_m: 14.1421, y_m: 14.1421, psi_deg: -135.0, v_m_s: 2.0}, waypoints: [[-14.1421, -14.1421]]}
  - {name: uav3, start: {x_m: 0.0000, y_m: 20.0000, psi_deg: -90.0, v_m_s: 2.0}, waypoints: [[-0.0000, -20.0000]]}
  - {name: uav4, start: {x_m: -14.1421, y_m: 14.1421, psi_deg: -45.0, v_m_s: 2.0}, waypoints: [[14.1421, -14.1421]]}
  - {name: uav5, start: {x_m: -20.0000, y_m: 0.0000, psi_deg: 0.0, v_m_s: 2.0}, waypoints: [[20.0000, -0.0000]]}
  - {name: uav6, start: {x_m: -14.1421, y_m: -14.1421, psi_deg: 45.0, v_m_s: 2.0}, waypoints: [[14.1421, 14.1421]]}
  - {name: uav7, start: {x_m: -0.0000, y_m: -20.0000, psi_deg: 90.0, v_m_s: 2.0}, waypoints: [[0.0000, 20.0000]]}
  - {name: uav8, start: {x_m: 14.1421, y_m: -14.1421, psi_deg: 135.0, v_m_s: 2.0}, waypoints: [[-14.1421, 14.1421]]}
expected:
  goal_reached: true
  collided: false
  min_separation_gt_m: 1.7
