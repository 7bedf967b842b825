name: overtaken_blind
description: A faster intruder overtakes from dead astern, inside the 90 deg blind sector behind the field of regard, on the UAV's own track. Nothing can avoid what it cannot see; the evaluation must report the collision.
profile: agile
duration_s: 20
start: {x_m: 0.0, y_m: 0.0, psi_deg: 90.0, v_m_s: 2.0}
waypoints: [[0.0, 60.0]]
intruders:
  # 12 m behind, closing at 2 m/s: within 0.5 m at t = 5.75 s
  - {name: overtaker, position: [0.0, -12.0], velocity: [0.0, 4.0], radius_m: 0.5}
expected:
  goal_reached: false
  collided: true
