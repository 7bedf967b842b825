name: head_on
description: The fault campaign's encounter (real time, about 12 s). Northbound at 2 m/s; an intruder head-on at 1.5 m/s, 0.3 m off the track, entering the 10 m sensing range at t = 4 s.
profile: agile
duration_s: 20
start: {x_m: 0.0, y_m: 0.0, psi_deg: 90.0, v_m_s: 2.0}
waypoints: [[0.0, 30.0]]
intruders:
  # Without avoidance the miss distance is 0.3 m at t = 6.9 s (a collision: radius 0.5 m).
  - {name: intruder_1, position: [0.3, 24.0], velocity: [0.0, -1.5], radius_m: 0.5}
expected:
  goal_reached: true
  collided: false
  min_separation_gt_m: 1.7
