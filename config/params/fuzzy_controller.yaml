# Parameters of the fuzzy_controller node (uav_fuzzy_nav.controller_node).
fuzzy_controller:
  ros__parameters:
    use_sim_time: true
    profile: agile
    oaflc: oaflc
    ptflc: ptflc
    cmd_vel_stamped: false
    sync_inputs: [scan]
    sync_timeout_s: 0.25
