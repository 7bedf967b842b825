name: v1_overflight
description: Scenario 5 (a slow UAV northbound, an intruder crossing west to east on a collision course), with a second aircraft crossing right over the UAV's track 100 m above it.
paper: "Ours (the paper is planar): scenario 5 (Fig. 19a) with a vertical geometry. Only the intruder at the UAV's altitude is a conflict (eq. 10 and |dz| < h_m at a common time)."
profile: agile
profile_overrides:
  guidance: {cruise_speed_m_s: 1.0}
duration_s: 120
start: {x_m: 0.0, y_m: 0.0, psi_deg: 90.0, v_m_s: 1.0}
waypoints: [[0.0, 30.0], [0.0, 45.0]]
intruders:
  # Without avoidance both reach (0, 14) at t = 14 s.
  - {name: intruder_1, position: [-21.0, 14.0], velocity: [1.5, 0.0], radius_m: 0.5}
  # Over the UAV at about t = 7 s, 100 m up: horizontally a collision, vertically far clear.
  - {name: above, position: [10.0, 7.0], velocity: [-1.5, 0.0], radius_m: 0.5, altitude_m: 100.0}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  resolution_direction: acw
  intruder_resolutions: [intruder_1]
  notes: The aircraft 100 m above raises no conflict; the one at the UAV's altitude is resolved anticlockwise as in scenario 5.
