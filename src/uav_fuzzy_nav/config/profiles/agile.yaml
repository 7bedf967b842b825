# Table 3 with a realistic turn rate for a small UAV at 1-2 m/s: 30 deg/s (a coordinated
# turn at 2 m/s needs only ~3 deg of bank for it). Every other Table 3 value is paper's; the
# guidance engages a little later (8 m) and looks 10 s ahead, as the faster turn allows.
base: paper
name: agile
description: Table 3 with omega_max 30 deg/s (realistic small-UAV turn rate).
vehicle:
  omega_max_deg_s: 30.0
guidance:
  safety_boundary_m: 8.0
  lookahead_s: 10.0
