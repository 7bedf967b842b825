"""Safety integrity in the mode a user runs: real time, three node processes, foreign
publishers, both cores kept busy by background processes (nice 10). The short set of the fault
campaign (``make faults`` runs them all): each fault is injected just before the resolution of
a head-on encounter, and the result is measured from the sim's truth file and a probe on the
topics."""
import os

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)

import pytest  # noqa: E402
import rclpy  # noqa: E402

from uav_fuzzy_sim.graph.campaign import SHORT, run_fault  # noqa: E402
from uav_fuzzy_sim.graph.truth import read_truth  # noqa: E402

R_A = 1.7
pytestmark = pytest.mark.realtime


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.mark.parametrize("fault", SHORT)
def test_a_fault_before_the_resolution_keeps_commands_flowing_and_the_truth_complete(ros, tmp_path, background_load,
                                                                                    fault):
    r = run_fault(fault, tmp_path, rclpy)
    assert r.completed, r.note
    assert r.bad_commands == 0 and r.commands > 100
    # a command every control period, whatever the fault: at the vehicle (the sim's truth; the
    # probe in this loaded test process reports its own gap too, in the table)
    assert r.longest_cmd_age_periods <= 3, r
    assert set(r.exit_codes.values()) == {0}, r.exit_codes  # nothing crashed (SIGSTOP'd nodes resume)
    truth = read_truth(tmp_path / fault.replace(":", "_") / "truth.csv")  # contiguous steps, or it raises
    assert r.steps == len(truth) > 100 and r.min_separation_m == round(min(t.min_separation_m for t in truth), 4)
    assert r.collided == any(t.collided for t in truth)
    if fault in ("stop:conflict_detector", "conflicts_rejected"):
        # FAILSAFE within 3 periods of the conflicts going stale. What follows is degraded
        # control (own scan only, the intruder unknown): the separation is whatever the truth
        # says (docs/fault-campaign.md "Fault campaign" reports it; with every conflict rejected it collides).
        assert r.failsafe_entry_s is not None and r.failsafe_after_stale_periods <= 3.0, r
        assert r.diagnostics_errors.get("fuzzy_controller", 0) >= 1  # ERROR on /diagnostics in FAILSAFE
    else:  # a foreign publisher reusing the intruder's id, a ghost odometry, a best-effort scan,
        # odometry at half the control rate (the last command held between): resolved as usual
        if fault != "odom_10hz":  # 2 periods between odometries, 2.5 of deadline: load may cross it
            assert r.failsafe_entry_s is None, (r.failsafe_reason, r)  # the reason first: the repr is cut
            assert r.diagnostics_errors.get("fuzzy_controller", 0) == 0
        assert r.min_separation_m > R_A and not r.collided, r


@pytest.mark.parametrize("fault", ["kill:fuzzy_controller", "stop:fuzzy_controller"])
def test_a_hot_standby_keeps_the_vehicle_avoiding_when_the_controller_dies_or_stops(ros, tmp_path, background_load,
                                                                                   fault):
    """The controller SIGKILLed (respawned) or SIGSTOPped for 2 s just before the resolution,
    with a hot standby beside it (``Graph(standby=True)``, its own process): the vehicle never
    flies more than 3 steps on one command nor its own loiter failsafe, and keeps r_a (without
    the standby: 20-39 steps on one command, then the loiter; docs/fault-campaign.md)."""
    r = run_fault(fault, tmp_path, rclpy, standby=True)
    assert r.completed, r.note
    assert r.bad_commands == 0 and set(r.exit_codes.values()) == {0}, r
    assert r.longest_cmd_age_periods <= 3 and r.vehicle_failsafe_steps == 0, r
    assert r.min_separation_m > R_A and not r.collided, r
    assert r.respawns == (1 if fault.startswith("kill") else 0), r
    log = (tmp_path / fault.replace(":", "_") / "logs" / "fuzzy_controller_standby.log").read_text()
    assert "taking over cmd_vel" in log and "standing by" in log  # it took over, and handed back
