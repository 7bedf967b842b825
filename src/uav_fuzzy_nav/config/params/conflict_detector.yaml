# Parameters of the conflict_detector node (uav_fuzzy_nav.detector_node); see docs/ros-interface.md "Parameters".
# Keyed /**/conflict_detector so that the file applies under any namespace (bringup --namespace, a foreign launch).
/**/conflict_detector:
  ros__parameters:
    use_sim_time: true
    profile: agile
    # d_m_m, lookahead_s: 0 (the default) takes the profile's, their one home
    sync_inputs: [scan, intruders]
    rate_hz: 20.0
    sync_wait_periods: 0.5
    input_deadline_periods: 2.0
    lockstep: false
    liveness_s: 2.0
    intruder_topics: [intruders]
    intruder_timeout_s: 1.0
    track_gate_m: 2.0
    publish_markers: true
    markers_period_s: 0.1
    publish_bands: true
