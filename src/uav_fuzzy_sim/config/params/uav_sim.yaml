# Parameters of the uav_sim node (uav_fuzzy_sim.sim_node); see docs/ros-interface.md "Parameters".
# Keyed /**/uav_sim so that the file applies under any namespace (bringup --namespace, a foreign launch).
/**/uav_sim:
  ros__parameters:
    scenario: s1_straight
    profile: ""
    clock_mode: lockstep
    lockstep_resend_s: 2.0
    wait_for_nodes: [conflict_detector, fuzzy_controller]
    start_delay_s: 0.5
    cmd_vel_stamped: false
    cmd_timeout_s: 0.5
    truth_file: ""
    stop_on_collision: true
    # sensor faults on what is published (docs/fault-campaign.md "Faults"); all off by default
    fault_intruder_pos_sigma_m: 0.0
    fault_intruder_vel_sigma_m_s: 0.0
    fault_range_sigma_m: 0.0
    fault_drop_rate: 0.0
    fault_delay_steps: 0
    fault_seed: 0
    fault_odom_every_steps: 1
    fault_scan_best_effort: false
