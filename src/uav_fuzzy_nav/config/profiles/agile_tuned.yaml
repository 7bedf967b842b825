# agile (Table 3 with omega_max 30 deg/s) with the tuned intruder resolution of docs/evaluation.md "Safety":
# the PTFLC steers onto the eq. 11-13 heading (theta_w scaled by 3). Every other value is agile's.
base: agile
name: agile_tuned
description: "agile with the tuned intruder resolution: the PTFLC steers onto the eq. 11-13 heading."
guidance:
  intruder_resolution: heading
  intruder_heading_gain: 3.0
