# Table 3 as written. The 5 deg/s turn rate gives a turn radius of 11.5 m at 1 m/s,
# larger than the 10 m sensing range: most encounters cannot keep r_a = 1.7 m with it
# (README "Profiles"). The guidance engages at the full sensing range to give it room.
name: paper
description: Table 3 of the paper as written (omega_max 5 deg/s).
vehicle:
  v_min_m_s: 1.0
  v_max_m_s: 2.0
  a_max_m_s2: 0.6
  omega_max_deg_s: 5.0
  tau_v_s: 3.0
  tau_theta_s: 0.3
  dt_s: 0.05
sensing:
  range_m: 10.0
  field_of_regard_deg: 270.0
  beams: 271
guidance:
  r_a_m: 1.7
  safety_boundary_m: 9.0
  eta_band_m: 1.0
  d_m_m: 3.0
  lookahead_s: 15.0
  side_hold_deg: 45.0
  track_angle_deg: 90.0
  track_hysteresis_deg: 10.0
  waypoint_radius_m: 1.0
  abort_radius_m: 2.5
  heading_gain_1_s: 1.5
  speed_gain_1_s: 1.0
  cruise_speed_m_s: 2.0
  approach_slowdown_m: 4.0
# Kinematic bands (README "Bands"): candidate headings every 5 deg, speeds every 0.1 m/s, each
# manoeuvre predicted at the vehicle's own step (time_step_s 0 = vehicle.dt_s) over the
# guidance's lookahead_s against d_m_m. The same grids suit agile (30 deg/s).
bands:
  heading_resolution_deg: 5.0
  speed_resolution_m_s: 0.1
  time_step_s: 0.0
