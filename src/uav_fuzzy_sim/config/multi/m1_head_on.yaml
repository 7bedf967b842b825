name: m1_head_on
description: Two equipped UAVs head-on on one line, each flying to the other's start.
paper: "Beyond the paper (its future work: cooperative UAVs). Both run the cascade; the reciprocity rule (resolution_sense cooperative) has both deviate right (a collision course is a tie, which goes to cw)."
profile: agile
profile_overrides:
  guidance: {resolution_sense: cooperative}
duration_s: 60
vehicles:
  # Without avoidance they meet at (20, 0) at t = 5 s.
  - {name: uav1, start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}, waypoints: [[40.0, 0.0]],
     expected: {resolution_direction: cw}}
  - {name: uav2, start: {x_m: 40.0, y_m: 0.0, psi_deg: 180.0, v_m_s: 2.0}, waypoints: [[0.0, 0.0]],
     expected: {resolution_direction: cw}}
expected:
  goal_reached: true
  collided: false
  min_separation_gt_m: 1.7
  notes: Both turn right (cw) and pass port to port; neither mirrors the other.
