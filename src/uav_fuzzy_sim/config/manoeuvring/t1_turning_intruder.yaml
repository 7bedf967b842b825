name: t1_turning_intruder
description: Scenario 5's slow UAV northbound; an intruder eastbound at 1.5 m/s that would pass 6.7 m ahead turns right toward the own-ship's path near the CPA.
paper: "Not in the paper (its intruders fly straight, section 2.2): the detector's straight-line CPA meets a turn it cannot predict."
profile: agile
profile_overrides:
  guidance: {cruise_speed_m_s: 1.0}
duration_s: 120
start: {x_m: 0.0, y_m: 0.0, psi_deg: 90.0, v_m_s: 1.0}
waypoints: [[0.0, 30.0], [0.0, 45.0]]
intruders:
  # Straight on it would pass 6.66 m from the own-ship (at t = 16.5 s); from t = 8 s it turns
  # right at 10 deg/s for 6 s (60 deg), and without avoidance the two pass 0.33 m apart at t = 15.7 s.
  - name: intruder_1
    position: [-21.0, 22.0]
    velocity: [1.5, 0.0]
    radius_m: 0.5
    manoeuvre: {start_s: 8.0, duration_s: 6.0, turn_deg_s: -10.0}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  notes: Resolved once the manoeuvre shows in the intruder's reported track (the CPA is recomputed every period).
