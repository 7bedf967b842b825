"""The controller's real-time command policy (command_policy.py) on its own: which command a
period gets, what a step's outcome says, and that nothing out of limits ever leaves."""
import math

import numpy as np
import pytest

from uav_fuzzy_nav import command_policy as policy
from uav_fuzzy_nav.profile import load_profile

LIM = load_profile("agile").vehicle
PERIOD = 0.05
STEP = policy.Outcome("step", "CRUISE", "OK", "no obstacle inside the safety boundary and no conflict")


def timer(**kw):
    facts = dict(stepped=True, has_mission=True, odom_stale=False, odom_age_s=0.0, odom_rejected=0,
                 since_command_s=PERIOD, period_s=PERIOD, last=STEP, has_last_command=True)
    return policy.timer_outcome(**{**facts, **kw})


def test_a_command_that_left_less_than_a_period_ago_gets_nothing():
    assert timer(since_command_s=0.99 * PERIOD) is None
    assert timer(since_command_s=0.99 * PERIOD, odom_stale=True, stepped=False) is None


def test_before_the_first_step_the_period_waits_and_says_on_what():
    out = timer(stepped=False, has_mission=False)
    assert (out.kind, out.mode, out.level, out.reason, out.answers_step) == (
        "waiting", "WAITING", "OK", "no mission yet", False)
    assert timer(stepped=False).reason == "no odometry yet"


def test_stale_odometry_loiters_with_an_error_naming_the_age_and_the_rejections():
    out = timer(odom_stale=True, odom_age_s=0.126, odom_rejected=3)
    assert (out.kind, out.mode, out.level, out.stale, out.answers_step) == ("loiter", "FAILSAFE", "ERROR",
                                                                            ("odom",), False)
    assert out.reason == "odometry stale for 0.13 s (3 rejected): loitering"


def test_slow_odometry_holds_the_last_command_after_a_quarter_period_more():
    assert timer(since_command_s=1.2 * PERIOD) is None
    out = timer(since_command_s=policy.HOLD_AFTER_PERIODS * PERIOD)
    assert (out.kind, out.mode, out.level, out.answers_step) == ("hold", "CRUISE", "WARN", False)
    assert "last command held" in out.reason and STEP.kind == "step"  # the step's outcome is not changed
    assert timer(since_command_s=2 * PERIOD, has_last_command=False) is None


def test_the_loiter_is_v_min_and_a_left_turn_at_the_fraction_of_omega_max():
    assert policy.loiter_command(LIM) == (LIM.v_min_m_s, 0.5 * LIM.omega_max_rad_s)
    assert policy.loiter_command(LIM, 0.2) == (LIM.v_min_m_s, 0.2 * LIM.omega_max_rad_s)


@pytest.mark.parametrize("v, w", [(math.nan, 0.1), (1.5, math.inf), (-math.inf, -math.inf), (99.0, -99.0),
                                  (-5.0, 5.0), (1.5, 0.1)])
def test_every_command_published_is_finite_and_within_table_3(v, w):
    v_c, w_c = policy.safe_command(v, w, LIM)
    assert np.isfinite([v_c, w_c]).all()
    assert LIM.v_min_m_s <= v_c <= LIM.v_max_m_s and abs(w_c) <= LIM.omega_max_rad_s
    if not (np.isfinite(v) and np.isfinite(w)):
        assert (v_c, w_c) == (LIM.v_min_m_s, 0.0)  # a non-finite command becomes v_min straight
    elif (v, w) == (1.5, 0.1):
        assert (v_c, w_c) == (1.5, 0.1)


def test_a_step_warns_when_an_input_it_waits_for_was_late_or_the_scan_missing():
    ok = policy.step_outcome("AVOID", "intruder 3 in conflict", (), False, ())
    assert (ok.kind, ok.level, ok.reason) == ("step", "OK", "intruder 3 in conflict")
    late = policy.step_outcome("AVOID", "r", ("conflicts",), False, (), eta=0.25, track=3)
    assert (late.level, late.reason, late.eta, late.track) == ("WARN", "r; late input: conflicts", 0.25, 3)
    blind = policy.step_outcome("AVOID", "r", ("conflicts",), True, ("scan",))
    assert (blind.level, blind.reason) == ("WARN", "r; scan stale: waypoint abort check blind")


def test_the_degraded_mode_flies_v_min_unless_it_resolves_an_intruder():
    assert policy.degraded_command(2.0, 0.3, False, LIM) == (LIM.v_min_m_s, 0.3)
    assert policy.degraded_command(2.0, 0.3, True, LIM) == (2.0, 0.3)
    blind = policy.blind_outcome(("conflicts", "scan"))
    assert (blind.kind, blind.mode, blind.level) == ("loiter", "FAILSAFE", "ERROR")


def test_the_direction_latch_follows_tracks_not_rows():
    latch = policy.DirectionLatch()
    assert latch.directions(np.array([7, 9])).tolist() == [[0, 0]]
    latch.update(np.array([7, 9]), np.array([1, 0]))  # track 7 resolved one way, 9 not at all
    assert latch.directions(np.array([9, 7, 11])).tolist() == [[0, 1, 0]]  # rows reordered, a new track
    latch.update(np.array([9]), np.array([-1]))  # 7 gone from the step: its latch goes with it
    assert latch.by_track == {9: -1}
    latch.clear()
    assert latch.directions(np.array([9])).tolist() == [[0]]


def test_a_standby_publishes_only_once_the_primary_status_is_takeover_periods_old():
    period = 0.05
    assert not policy.standby_publishes(0.0, period) and not policy.standby_publishes(0.06, period)  # answering
    assert policy.standby_publishes(0.08, period) and policy.standby_publishes(float("inf"), period)  # silent, never heard
    assert not policy.standby_publishes(0.12, period, takeover_periods=3.0)
    assert policy.standby_publishes(float("nan"), period)  # an unknown age is no proof of life
    # a primary started again is WAITING until its first step, and may not reach every reader yet
    assert not policy.primary_answers("WAITING", 2, 2)
    assert all(policy.primary_answers(m, 2, 2) for m in ("CRUISE", "AVOID", "FAILSAFE", "DONE"))
    assert not policy.primary_answers("CRUISE", 1, 2) and policy.primary_answers("CRUISE", 3, 2)
