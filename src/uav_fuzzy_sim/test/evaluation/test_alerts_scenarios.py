"""Alert levels along the paper's two intruder scenarios, in-process (the detector's rule,
``alerting.update`` keyed by intruder, on every step the loop detects)."""
import numpy as np

from uav_fuzzy_nav import alerting as al
from uav_fuzzy_nav.guidance import CascadeController
from uav_fuzzy_sim.sim.dynamics import UAVState
from uav_fuzzy_sim.sim.loop import closed_loop_step, start_state
from uav_fuzzy_sim.sim.scenario import load_scenario


def alert_trace(name: str) -> dict[str, np.ndarray]:
    """Per step with the intruder in view: t, the eq. 10 flag, the raw and the shown level."""
    sc = load_scenario(name)
    prof = sc.profile
    volumes, ctl = al.AlertVolumes.of_profile(prof), CascadeController.from_config(prof)
    s = sc.start
    st = start_state(UAVState.make(s.x_m, s.y_m, np.radians(s.psi_deg), s.v_m_s), sc.waypoints, 1)
    state, out = al.AlertState(), []
    for k in range(int(round(sc.duration_s / prof.vehicle.dt_s))):
        new, rec = closed_loop_step(st, sc.world, ctl)
        d, m = rec.detection, rec.detection.intruder_metrics
        keep = np.flatnonzero(d.intruder_valid[0])
        metrics = (m.d_c_m[0, keep], m.tau_s[0, keep], m.range_m[0, keep])
        shown, state = al.update(state, keep, *metrics, k * prof.vehicle.dt_s, volumes)
        if len(keep):
            out.append((k * prof.vehicle.dt_s, m.conflict[0, 0], al.raw_levels(*metrics, volumes)[0], shown[0]))
        st = new
        if st.mission.done[0]:
            break
    return dict(zip(("t", "conflict", "raw", "shown"), (np.array(c) for c in zip(*out))))


def test_scenario_6_keeps_its_alert_between_the_two_engagements():
    """The fast UAV engages twice: the eq. 10 flag drops for 1.85 s in between (d_c just
    above d_m), the shown level stays WARNING until the intruder leaves the field of regard."""
    a = alert_trace("s6_fast_uav_intruder")
    on = np.flatnonzero(a["conflict"])
    gaps = np.diff(a["t"][on])
    assert round(gaps.max() / 0.05) - 1 == 37  # steps without a conflict between the engagements: 1.85 s
    assert (a["raw"] == al.CORRECTIVE).any() and (a["raw"][on[0]:on[-1]] < al.CORRECTIVE).sum() >= 30
    assert a["shown"][0] == al.CORRECTIVE  # in conflict from the first step in view
    top = np.flatnonzero(a["shown"] == al.WARNING)[0]
    assert (a["shown"][top:] == al.WARNING).all()  # never lowered; the intruder leaves the view held
    assert np.array_equal(a["raw"] >= al.CORRECTIVE, a["conflict"].astype(bool))


def test_scenario_5_clears_its_alert_while_the_intruder_is_still_in_view():
    """The slow UAV passes behind the intruder: WARNING, then PREVENTIVE while it is within the
    near range after the closest approach, then NONE for seconds before it leaves the view."""
    a = alert_trace("s5_slow_uav_intruder")
    shown = a["shown"]
    peak = int(np.argmax(shown))
    assert shown[0] == al.CORRECTIVE and shown[peak] == al.WARNING
    assert (np.diff(shown[:peak + 1]) >= 0).all() and (np.diff(shown[peak:]) <= 0).all()
    assert al.PREVENTIVE in shown[peak:] and shown[-1] == al.NONE
    cleared = peak + np.flatnonzero(shown[peak:] == al.NONE)[0]
    assert a["t"][-1] - a["t"][cleared] >= 3.0
