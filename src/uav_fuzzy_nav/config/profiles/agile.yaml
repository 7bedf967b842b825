# Table 3 with a realistic turn rate for a small UAV at 1-2 m/s: 30 deg/s (a coordinated
# turn at 2 m/s needs only ~3 deg of bank for it). Every other Table 3 value is paper's; the
# guidance engages a little later (8 m) and looks 10 s ahead, as the faster turn allows.
# The warning level (paper.yaml's rule: the time a full-rate turn needs to move the UAV d_m =
# 3 m sideways at 2 m/s, plus the 0.3 s lag) is 2.59 + 0.3 = 2.9 s at 30 deg/s; the other
# alert levels follow eq. 10's d_m and T (3 m, 10 s).
base: paper
name: agile
description: Table 3 with omega_max 30 deg/s (realistic small-UAV turn rate).
vehicle:
  omega_max_deg_s: 30.0
guidance:
  safety_boundary_m: 8.0
  lookahead_s: 10.0
alerts:
  warning: {tau_s: 2.9}
