name: v2_climbing_intruder
description: A slow UAV northbound at 50 m; an intruder crossing west to east, 28 m below it at first and climbing at 2 m/s, so that it reaches the UAV's altitude at the horizontal CPA; a second one descends through the UAV's altitude 16 s before its CPA, 29 m away, and passes 60 m below.
paper: "Ours (the paper is planar): scenario 5's horizontal geometry with vertical rates. A conflict needs the horizontal and the vertical windows to overlap: the climbing intruder is one, the descending one is not."
profile: agile
profile_overrides:
  guidance: {cruise_speed_m_s: 1.0}
duration_s: 120
start: {x_m: 0.0, y_m: 0.0, z_m: 50.0, psi_deg: 90.0, v_m_s: 1.0}
waypoints: [[0.0, 30.0], [0.0, 45.0]]
intruders:
  # Horizontally both reach (0, 14) at t = 14 s; vertically 50 - 28 + 2 x 14 = 50 m then.
  - {name: climbing, position: [-21.0, 14.0], velocity: [1.5, 0.0], radius_m: 0.5, altitude_m: 22.0, climb_m_s: 2.0}
  # Over the UAV's track at t = 24 s (at (0, 24)), at 80 - 3.75 x 24 = -10 m: 60 m below; level with it at t = 8 s, 29 m away.
  - {name: descending, position: [36.0, 24.0], velocity: [-1.5, 0.0], radius_m: 0.5, altitude_m: 80.0, climb_m_s: -3.75}
expected:
  goal_reached: true
  all_waypoints_handled: true
  aborted_waypoints: []
  collided: false
  min_separation_gt_m: 1.7
  resolution_direction: acw
  intruder_resolutions: [climbing]
  notes: The climbing intruder is a conflict at the CPA and is resolved anticlockwise; the descending one never is.
