# agile (Table 3 with omega_max 30 deg/s) with the tuned intruder resolution of README "Safety":
# the PTFLC steers onto the eq. 11-13 heading (theta_w scaled by 3). Every other value as agile.
name: agile_tuned
description: "agile with the tuned intruder resolution: the PTFLC steers onto the eq. 11-13 heading."
vehicle:
  v_min_m_s: 1.0
  v_max_m_s: 2.0
  a_max_m_s2: 0.6
  omega_max_deg_s: 30.0
  tau_v_s: 3.0
  tau_theta_s: 0.3
  dt_s: 0.05
sensing:
  range_m: 10.0
  field_of_regard_deg: 270.0
  beams: 271
guidance:
  r_a_m: 1.7
  safety_boundary_m: 8.0
  eta_band_m: 1.0
  d_m_m: 3.0
  lookahead_s: 10.0
  side_hold_deg: 45.0
  track_angle_deg: 90.0
  track_hysteresis_deg: 10.0
  waypoint_radius_m: 1.0
  abort_radius_m: 2.5
  heading_gain_1_s: 1.5
  speed_gain_1_s: 1.0
  cruise_speed_m_s: 2.0
  approach_slowdown_m: 4.0
  intruder_resolution: heading
  intruder_heading_gain: 3.0
