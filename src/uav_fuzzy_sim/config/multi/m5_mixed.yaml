name: m5_mixed
description: Two equipped UAVs crossing in a static field, with an unequipped intruder flying straight through the same crossing.
paper: "Beyond the paper. Equipped UAVs (the cascade, reciprocity rule) meet each other, an unequipped intruder (straight line, as in section 2.2) and static obstacles."
profile: agile
profile_overrides:
  guidance: {resolution_sense: cooperative}
duration_s: 90
vehicles:
  - {name: uav1, start: {x_m: 0.0, y_m: 0.0, psi_deg: 0.0, v_m_s: 2.0}, waypoints: [[50.0, 0.0]]}
  - {name: uav2, start: {x_m: 45.0, y_m: -12.0, psi_deg: 152.0, v_m_s: 2.0}, waypoints: [[5.0, 10.0]]}
obstacles:
  - {name: block_north, shape: square, center: [26.0, 16.0], size_m: 6.0, rotation_deg: 0.0}
  - {name: pylon_south, shape: circle, center: [16.0, -13.0], radius_m: 2.5}
intruders:
  # Unequipped, northbound between the block and the pylon; without avoidance
  # it passes (25, 0) at t = 12.5 s, as uav1 does.
  - {name: intruder_1, position: [30.0, -15.0], velocity: [-0.4, 1.2], radius_m: 0.5}
expected:
  goal_reached: true
  collided: false
  min_separation_gt_m: 1.7
