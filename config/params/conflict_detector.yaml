# Parameters of the conflict_detector node (uav_fuzzy_nav.detector_node).
conflict_detector:
  ros__parameters:
    use_sim_time: true
    profile: agile
    d_m_m: 3.0
    lookahead_s: 10.0
    sync_inputs: [scan, intruders]
    sync_timeout_s: 0.25
    intruder_timeout_s: 1.0
    publish_markers: true
    markers_period_s: 0.1
