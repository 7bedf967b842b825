# Table 3 as written. The 5 deg/s turn rate gives a turn radius of 11.5 m at 1 m/s,
# larger than the 10 m sensing range: most encounters cannot keep r_a = 1.7 m with it
# (docs/algorithm.md "Profiles"). The guidance engages at the full sensing range to give it room.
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
# Alert levels (DAIDALUS-like; docs/algorithm.md "Alert levels"). An intruder is inside a level when
# d_c < d_c_m with 0 <= tau < tau_s (eq. 7, 9), or nearer than range_m whatever its motion;
# the highest level it is inside wins. 0 for d_c_m / tau_s = eq. 10's d_m / T (3 m, 15 s here),
# so the levels follow the detector's d_m_m / lookahead_s overrides. For our vehicles (d_m 3 m,
# r_a 1.7 m, 1-2 m/s, sensing 10 m):
# - preventive: predicted to pass within 2 d_m = 6 m inside T (traffic that passes near without
#   a manoeuvre, with less than d_m to spare), or anything within d_m = 3 m (a co-moving
#   intruder has tau = inf and would never alert; a diverging one has just passed);
# - corrective: eq. 10 itself (d_c < d_m, 0 <= tau < T): exactly when the cascade manoeuvres;
# - warning: the eq. 10 conflict with tau below the time a full-rate turn needs to move the
#   UAV d_m sideways at the 2 m/s cruise speed, (v / omega)(1 - cos(omega t)) = d_m, plus the
#   0.3 s turn-rate lag: at 5 deg/s 5.93 + 0.3 = 6.2 s (the resolution is late from then on).
# Raised at once; lowered after hold_s outside the level widened by the release margins
# (0.6 m = 0.2 d_m, where the cascade releases its resolution direction too; 0.5 s on tau).
alerts:
  preventive: {d_c_m: 6.0, tau_s: 0.0, range_m: 3.0}
  corrective: {d_c_m: 0.0, tau_s: 0.0, range_m: 0.0}
  warning: {d_c_m: 0.0, tau_s: 6.2, range_m: 0.0}
  hold_s: 1.0
  release_margin_m: 0.6
  release_margin_s: 0.5
# Kinematic bands (docs/algorithm.md "Bands"): candidate headings every 5 deg, speeds every 0.1 m/s, each
# manoeuvre predicted at the vehicle's own step (time_step_s 0 = vehicle.dt_s) over the
# guidance's lookahead_s against d_m_m, widened by the bound of what that discrete prediction may
# stray from the continuous-time vehicle (continuous_margin: bound; 6 mm at Table 3's lag).
# The same grids suit agile (30 deg/s).
bands:
  heading_resolution_deg: 5.0
  speed_resolution_m_s: 0.1
  time_step_s: 0.0
  continuous_margin: bound
