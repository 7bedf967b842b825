# test/test_multi_graph.py: an equipped UAV and a vehicle driven from outside (a foreign
# publisher on /uav2/cmd_vel flies it straight north at 1.6 m/s), on a collision course.
name: multi_external
description: uav1 (our graph) eastbound; uav2 (external) northbound across its path.
profile: agile
profile_overrides:
  guidance: {resolution_sense: cooperative}
duration_s: 60
vehicles:
  # Without avoidance both reach (20, 0) at t = 10 s.
  - {name: uav1, start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}, waypoints: [[40.0, 0.0]],
     expected: {goal_reached: true, collided: false, min_separation_gt_m: 1.7}}
  - {name: uav2, controller: external, start: {x_m: 20.0, y_m: -16.0, psi_deg: 90.0, v_m_s: 1.6},
     waypoints: [[20.0, 40.0]]}
expected:
  goal_reached: true
  collided: false
