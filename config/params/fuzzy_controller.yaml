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
    odom_timeout_s: 0.1
    conflicts_timeout_s: 0.1
    failsafe_turn_fraction: 0.5
