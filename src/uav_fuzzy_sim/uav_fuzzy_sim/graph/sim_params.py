"""The sim node's parameters (one ``ParamSpec`` each, docs/ros-interface.md "Parameters") and
the frozen ``SimConfig`` they are gathered into, validated once."""
from __future__ import annotations

import dataclasses

from uav_fuzzy_nav.ros.params import ParameterError, ParamSpec, frame_specs
from uav_fuzzy_nav.ros.spin import executor_spec

from ..sim.faults import SensorFaults
from ..sim.scenario import Scenario, load_scenario

PARAMS = [
    executor_spec(),
    ParamSpec("scenario", "s1_straight", "scenario name in config/scenarios or a YAML path", read_only=True),
    ParamSpec("profile", "", "override the scenario's profile ('' = the scenario's)", read_only=True),
    ParamSpec("clock_mode", "lockstep", "lockstep or realtime", read_only=True, choices=("lockstep", "realtime")),
    ParamSpec("lockstep_resend_s", 2.0, "lockstep: no command within this wall time is a stall: report it and "
              "re-send the same state (s)", 0.01, 600.0),
    ParamSpec("wait_for_nodes", ["conflict_detector", "fuzzy_controller"], "nodes (names in this namespace) that "
              "must subscribe to odom before the first step ([none]: start at once)", read_only=True),
    ParamSpec("start_delay_s", 0.5, "wall time between graph connected and the first step (s)", 0.0, 60.0),
    ParamSpec("cmd_vel_stamped", False, "subscribe to geometry_msgs/TwistStamped instead of Twist", read_only=True),
    ParamSpec("cmd_timeout_s", 0.5, "realtime: the vehicle loiters on its own after this long without a command (s)",
              0.01, 600.0),
    ParamSpec("truth_file", "", "write the ground truth of every step to this CSV file ('' = none)", read_only=True),
    ParamSpec("stop_on_collision", True, "end the run at the first step with a collision", read_only=True),
    # the one world frame everything is published in (set it to odom to feed a REP 105 odom stack)
    *frame_specs(odom=False),
    # sensor faults (faults.SensorFaults): on what is published, never on the truth the sim flies
    ParamSpec("fault_intruder_pos_sigma_m", 0.0, "Gaussian noise on published intruder positions (m)", 0.0, 100.0,
              read_only=True),
    ParamSpec("fault_intruder_vel_sigma_m_s", 0.0, "Gaussian noise on published intruder velocities (m/s)", 0.0, 100.0,
              read_only=True),
    ParamSpec("fault_range_sigma_m", 0.0, "Gaussian noise on published scan ranges (m)", 0.0, 100.0, read_only=True),
    ParamSpec("fault_drop_rate", 0.0, "probability that a step's scan and intruder update is lost (realtime: not "
              "sent; lockstep: the last one sent again, as in-process)", 0.0, 1.0, read_only=True),
    ParamSpec("fault_delay_steps", 0, "scan and intruders published this many steps late", 0, 100, read_only=True),
    ParamSpec("fault_seed", 0, "seed of the fault random numbers", 0, 2**31 - 1, read_only=True),
    ParamSpec("fault_odom_every_steps", 1, "realtime: publish odometry only every n-th step (a slow odometry)", 1, 100,
              read_only=True),
    ParamSpec("fault_scan_best_effort", False, "publish the scan best-effort (sensor-data QoS)", read_only=True),
    ParamSpec("vehicle_interface", "ros", "how the own-ship talks: ros (odom, cmd_vel), ardupilot (ArduPilot's DDS "
              "topics under ap_prefix: pose/filtered, twist/filtered, navsat out; cmd_vel in) or mavlink (a PX4-like "
              "MAVLink vehicle on mavlink_url, its intruders as ADSB_VEHICLE); both real time, one vehicle; the scan "
              "stays a ROS topic (a lidar beside the autopilot)", read_only=True, choices=("ros", "ardupilot", "mavlink")),
    ParamSpec("ap_prefix", "/ap", "vehicle_interface ardupilot: where the topics are (AP_DDS: /ap)", read_only=True),
    ParamSpec("mavlink_url", "udpout:127.0.0.1:14540", "vehicle_interface mavlink: the vehicle's pymavlink connection "
              "(udpout to the bridge's udpin, as PX4 SITL sends to 14540)", read_only=True),
    ParamSpec("mavlink_mode", "offboard", "vehicle_interface mavlink: the PX4 mode the vehicle reports (offboard "
              "flies setpoints; posctl refuses them)", read_only=True, choices=("offboard", "posctl")),
    ParamSpec("adsb_url", "", "also send the intruders as ADSB_VEHICLE at 5 Hz from a stand-alone receiver on this "
              "pymavlink connection (e.g. udpout:127.0.0.1:14550 to the traffic node; '' = none)", read_only=True),
    ParamSpec("home_lat_deg", -35.363261, "vehicle_interface ardupilot / mavlink, adsb_url: home (the local frame's "
              "origin) latitude (ArduPilot SITL's default)", -90.0, 90.0, read_only=True),
    ParamSpec("home_lon_deg", 149.16523, "home longitude (deg)", -180.0, 180.0, read_only=True),
    ParamSpec("home_alt_m", 584.0, "home altitude above mean sea level (m)", -500.0, 1.0e4, read_only=True),
]


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """The sim node's parameters, gathered once (and replaced on a valid update)."""

    scenario: Scenario
    clock_mode: str
    lockstep_resend_s: float
    wait_for_nodes: tuple[str, ...]
    start_delay_s: float
    cmd_vel_stamped: bool
    cmd_timeout_s: float
    truth_file: str
    stop_on_collision: bool
    faults: SensorFaults
    fault_drop_rate: float
    fault_seed: int
    fault_odom_every_steps: int
    fault_scan_best_effort: bool
    vehicle_interface: str = "ros"
    ap_prefix: str = "/ap"
    home: tuple[float, float, float] = (-35.363261, 149.16523, 584.0)
    mavlink_url: str = "udpout:127.0.0.1:14540"
    mavlink_mode: str = "offboard"
    adsb_url: str = ""


def make_config(values: dict) -> SimConfig:
    lockstep = values["clock_mode"] == "lockstep"
    if lockstep and values["fault_odom_every_steps"] != 1:
        raise ParameterError("parameter fault_odom_every_steps: must be 1 in lockstep (each step needs a command, "
                             "and commands answer odometry)")
    # lockstep: a lost update is the last one again (the in-process model, deterministic);
    # realtime: the message is really not sent
    faults = SensorFaults(values["fault_intruder_pos_sigma_m"], values["fault_intruder_vel_sigma_m_s"],
                          values["fault_range_sigma_m"], values["fault_drop_rate"] if lockstep else 0.0,
                          values["fault_delay_steps"])
    nodes = tuple(n for n in values["wait_for_nodes"] if n and n != "none")
    scenario = load_scenario(values["scenario"], values["profile"] or None)
    if values["vehicle_interface"] != "ros" and (lockstep or scenario.multi):
        raise ParameterError(f"parameter vehicle_interface: {values['vehicle_interface']} needs clock_mode realtime "
                             "and one vehicle (an autopilot's interface carries no step stamp and names no vehicle)")
    if values["adsb_url"] and (lockstep or scenario.multi):
        raise ParameterError("parameter adsb_url: needs clock_mode realtime and one vehicle (a receiver's reports "
                             "carry no step stamp; its addresses are one vehicle's traffic)")
    return SimConfig(scenario, values["clock_mode"],
                     values["lockstep_resend_s"], nodes, values["start_delay_s"], values["cmd_vel_stamped"],
                     values["cmd_timeout_s"], values["truth_file"], values["stop_on_collision"], faults,
                     values["fault_drop_rate"], values["fault_seed"], values["fault_odom_every_steps"],
                     values["fault_scan_best_effort"], values["vehicle_interface"], values["ap_prefix"],
                     (values["home_lat_deg"], values["home_lon_deg"], values["home_alt_m"]), values["mavlink_url"],
                     values["mavlink_mode"], values["adsb_url"])
