# Parameters of the fuzzy_controller node (uav_fuzzy_nav.controller_node); see docs/ros-interface.md "Parameters".
# Keyed /**/fuzzy_controller so that the file applies under any namespace (bringup --namespace, a foreign launch).
/**/fuzzy_controller:
  ros__parameters:
    use_sim_time: true
    profile: agile
    oaflc: oaflc
    ptflc: ptflc
    cmd_vel_stamped: false
    sync_inputs: [scan]
    rate_hz: 20.0
    sync_wait_periods: 0.5
    input_deadline_periods: 2.0
    odom_deadline_periods: 2.5
    lockstep: false
    liveness_s: 2.0
    failsafe_turn_fraction: 0.5
    # degraded mode (no usable conflicts): the controller's own intruder tracks; these must
    # equal the detector's (bringup refuses to start when a value shared by the two files differs)
    intruder_topics: [intruders]
    intruder_timeout_s: 1.0
    track_gate_m: 2.0
