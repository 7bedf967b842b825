name: t2_decelerating_intruder
description: Scenario 5's slow UAV northbound; an intruder eastbound at 1.5 m/s that would cross 4.4 m ahead slows to 0.7 m/s near the CPA, into the own-ship's path.
paper: "Not in the paper (its intruders fly at constant speed, section 2.2): the detector's straight-line CPA meets a speed change it cannot predict."
profile: agile
profile_overrides:
  guidance: {cruise_speed_m_s: 1.0}
duration_s: 120
start: {x_m: 0.0, y_m: 0.0, psi_deg: 90.0, v_m_s: 1.0}
waypoints: [[0.0, 30.0], [0.0, 45.0]]
intruders:
  # At constant speed it would cross 4.44 m from the own-ship (at t = 16.3 s); from t = 8 s it
  # slows at 0.2 m/s^2 for 4 s (1.5 -> 0.7 m/s), and without avoidance the two collide at t = 20 s.
  - name: intruder_1
    position: [-22.0, 20.0]
    velocity: [1.5, 0.0]
    radius_m: 0.5
    manoeuvre: {start_s: 8.0, duration_s: 4.0, accel_m_s2: -0.2}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  notes: Resolved once the manoeuvre shows in the intruder's reported track (the CPA is recomputed every period).
