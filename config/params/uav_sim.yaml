# Parameters of the uav_sim node (uav_fuzzy_sim.sim_node); see README "Parameters".
uav_sim:
  ros__parameters:
    scenario: s1_straight
    profile: ""
    clock_mode: lockstep
    lockstep_timeout_s: 2.0
    wait_for_subscribers: 2
    start_delay_s: 0.5
    cmd_vel_stamped: false
