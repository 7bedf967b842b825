name: m2_crossing
description: Two equipped UAVs crossing at 90 degrees, on a collision course at the crossing point.
paper: "Beyond the paper. Both run the cascade with the reciprocity rule (resolution_sense cooperative)."
profile: agile
profile_overrides:
  guidance: {resolution_sense: cooperative}
duration_s: 60
vehicles:
  # Without avoidance both reach (20, 0) at t = 10 s.
  - {name: uav1, start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}, waypoints: [[40.0, 0.0]],
     expected: {resolution_direction: cw}}
  - {name: uav2, start: {x_m: 20.0, y_m: -20.0, psi_deg: 90.0, v_m_s: 2.0}, waypoints: [[20.0, 20.0]],
     expected: {resolution_direction: cw}}
expected:
  goal_reached: true
  collided: false
  min_separation_gt_m: 1.7
