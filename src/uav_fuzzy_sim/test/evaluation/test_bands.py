"""The kinematic bands (``uav_fuzzy_nav.bands``) against brute force: every candidate manoeuvre
flown with the simulator's own ``dynamics.step`` at the vehicle's dt, under a command law written
here from the manoeuvre's definition (not the core's propagator), and the true minimum
separation to the straight-line intruders over the look-ahead measured at every step."""
from dataclasses import replace

import numpy as np
import pytest

from uav_fuzzy_nav import bands as bd
from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav.perception import detect, scan_angles
from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.sim.dynamics import UAVState, step

#: a candidate whose brute-force minimum separation is this close to d_m may fall either way
#: (the bands measure along each step's chord, the brute force at the samples: they differ by
#: a few mm at most)
TOLERANCE_M = 0.01


def random_encounters(rng, E, prof):
    """E own-ship states (any heading, speed in the limits, any turn rate up to the limit) and
    1-3 intruders each within about the sensing range, moving at up to 2.5 m/s."""
    lim = prof.vehicle
    pos = rng.uniform(-50, 50, (E, 2))
    psi = rng.uniform(-np.pi, np.pi, E)
    v = rng.uniform(lim.v_min_m_s, lim.v_max_m_s, E)
    omega = rng.uniform(-1, 1, E) * lim.omega_max_rad_s
    N = 3
    rng_i = rng.uniform(3.5, 12.0, (E, N))
    brg = psi[:, None] + rng.uniform(-np.pi, np.pi, (E, N))
    ip = pos[:, None, :] + rng_i[..., None] * np.stack([np.cos(brg), np.sin(brg)], -1)
    speed = rng.uniform(0.0, 2.5, (E, N))
    course = rng.uniform(-np.pi, np.pi, (E, N))
    iv = speed[..., None] * np.stack([np.cos(course), np.sin(course)], -1)
    present = np.arange(N)[None, :] < rng.integers(1, N + 1, E)[:, None]
    ip = np.where(present[..., None], ip, pos[:, None, :] + 1e4)  # absent: far away (out of range)
    return pos, psi, v, omega, ip, iv


def in_view(pos, psi, v, ip, iv, prof):
    """The detector's own validity mask (``Detection.intruder_valid``)."""
    angles = scan_angles(prof.sensing)
    vel = np.stack([v * np.cos(psi), v * np.sin(psi)], -1)
    det = detect(pos, vel, psi, np.full((len(psi), len(angles)), np.inf), angles, ip, iv, prof.sensing,
                 prof.guidance)
    return det.intruder_valid


def brute_force(pos, psi, v, omega, ip, iv, valid, targets, v_cmds, prof, lag_overshoot=True):
    """Fly every (encounter, candidate) with dynamics.step: (min separation (E, C), first sample
    time below d_m (E, C), inf if none). ``targets``: unwrapped target headings (E, C).
    ``lag_overshoot=False`` flies a wrong law (the lag's overshoot left out), to show the test sees it."""
    lim, g = prof.vehicle, prof.guidance
    E, C = targets.shape
    dt = lim.dt_s
    steps = int(np.ceil(g.lookahead_s / dt - 1e-9))
    rep = lambda a: np.repeat(a, C)  # noqa: E731
    state = UAVState.make(rep(pos[:, 0]), rep(pos[:, 1]), rep(psi), rep(v), rep(omega))
    heading = rep(psi)  # unwrapped
    target, v_c = targets.reshape(-1), v_cmds.reshape(-1)
    ip_r, iv_r, ok = (np.repeat(a, C, axis=0) for a in (ip, iv, valid))
    min_sep = np.full(E * C, np.inf)
    first = np.full(E * C, np.inf)
    for k in range(steps + 1):
        t = k * dt
        d = np.linalg.norm(state.position[:, None, :] - (ip_r + iv_r * t), axis=-1)
        d = np.where(ok, d, np.inf).min(axis=1)
        min_sep = np.minimum(min_sep, d)
        first = np.where((d < g.d_m_m) & ~np.isfinite(first), t, first)
        if k == steps:
            break
        # the manoeuvre: turn at the limit until the heading the lag settles on (psi + omega
        # tau_theta) reaches the target, the last step taking the fraction that lands it there
        settle = heading + state.omega_rad_s * lim.tau_theta_s * lag_overshoot
        u = np.clip((target - settle) / dt, -lim.omega_max_rad_s, lim.omega_max_rad_s)
        new = step(state, v_c, u, lim)
        heading = heading + cf.wrap_angle(new.psi_rad - state.psi_rad)
        state = new
    return min_sep.reshape(E, C), first.reshape(E, C)


def candidates(psi, v, prof):
    """The targets and speed commands of every candidate (headings, then speeds), by definition."""
    lim = prof.vehicle
    h, s = bd.candidate_headings(prof), bd.candidate_speeds(prof)
    t_head = psi[:, None] + cf.wrap_angle(h[None, :] - psi[:, None])
    t_speed = np.repeat(psi[:, None], len(s), axis=1)
    v_head = np.repeat(np.clip(v, lim.v_min_m_s, lim.v_max_m_s)[:, None], len(h), axis=1)
    return np.hstack([t_head, t_speed]), np.hstack([v_head, np.broadcast_to(s, (len(psi), len(s)))])


def compare(profile, seed, lag_overshoot=True):
    """300 random encounters: the bands, the brute force, and where they differ. The bands' own
    discrete model is compared (``continuous_margin: none``): the margin is the continuous-time
    check's (below)."""
    prof = load_profile(profile)
    prof = replace(prof, bands=replace(prof.bands, continuous_margin="none"))
    rng = np.random.default_rng(seed)
    E = 300
    pos, psi, v, omega, ip, iv = random_encounters(rng, E, prof)
    valid = in_view(pos, psi, v, ip, iv, prof)
    assert (bd.intruders_in_view(pos, psi, ip, prof) == valid).all()
    b = bd.compute_bands(pos, psi, v, omega, ip, iv, valid, prof)
    targets, v_cmds = candidates(psi, v, prof)
    min_sep, first = brute_force(pos, psi, v, omega, ip, iv, valid, targets, v_cmds, prof, lag_overshoot)
    conflict = np.hstack([b.heading_conflict, b.speed_conflict])
    near = np.abs(min_sep - prof.guidance.d_m_m) < TOLERANCE_M
    return prof, E, valid, b, conflict, min_sep, first, near, conflict != (min_sep < prof.guidance.d_m_m)


@pytest.mark.parametrize("profile,seed", [("agile", 1), ("paper", 2)])
def test_bands_agree_with_brute_force_manoeuvres(profile, seed):
    prof, E, valid, b, conflict, min_sep, first, near, differ = compare(profile, seed)
    truth = min_sep < prof.guidance.d_m_m
    t_los = np.hstack([b.heading_time_to_los_s, b.speed_time_to_los_s])
    n = conflict.size
    msg = (f"{profile}: {E} encounters x {conflict.shape[1]} candidates = {n}: bands and brute force agree on "
           f"{n - differ.sum()} ({100 * (1 - differ.mean()):.3f} %); {differ.sum()} differ, {(differ & near).sum()} "
           f"of them within {TOLERANCE_M} m of d_m; {near.sum()} candidates are that close")
    assert not (differ & ~near).any(), msg
    # not vacuous: both outcomes common, in both kinds of band
    H = len(b.headings_rad)
    for part in (slice(0, H), slice(H, None)):
        assert 0.1 < truth[:, part].mean() < 0.9, (msg, truth[:, part].mean())
    # the first loss: the bands' continuous time is at most one step before the first sample below d_m
    both = conflict & truth
    gap = first[both] - t_los[both]
    assert gap.min() >= -1e-9 and gap.max() <= prof.vehicle.dt_s + 1e-9, (gap.min(), gap.max())
    # the minimum separation: along the chords, never above the samples', at most half a step of
    # relative motion below them, and within the tolerance of them near d_m (where the bands decide)
    d_min = np.hstack([b.heading_min_separation_m, b.speed_min_separation_m])
    seen = np.isfinite(min_sep)
    np.testing.assert_array_equal(np.isfinite(d_min), seen)
    gap = min_sep[seen] - d_min[seen]
    assert gap.min() >= -1e-9 and gap.max() <= 0.5 * prof.vehicle.dt_s * (prof.vehicle.v_max_m_s + 2.5), gap.max()
    near_dm = np.abs(d_min[seen] - prof.guidance.d_m_m) < 0.5
    assert gap[near_dm].max() < TOLERANCE_M, gap[near_dm].max()
    assert (valid.sum(axis=1) == 0).any() and (~valid).any()  # encounters with nothing in view, and intruders out of it
    print(msg)


def test_nothing_in_view_leaves_every_candidate_free():
    prof = load_profile("agile")
    pos, psi = np.zeros((2, 2)), np.array([0.0, 1.0])
    # an intruder on a collision course but behind (outside the 270 deg field of regard), and one beyond range
    ip = np.array([[[-4.0, 0.0]], [[30.0 * np.cos(1.0), 30.0 * np.sin(1.0)]]])
    iv = np.array([[[3.0, 0.0]], [[-2.0 * np.cos(1.0), -2.0 * np.sin(1.0)]]])
    valid = in_view(pos, psi, np.ones(2), ip, iv, prof)
    assert not valid.any()
    b = bd.compute_bands(pos, psi, np.full(2, 2.0), np.zeros(2), ip, iv, valid, prof)
    assert not b.heading_conflict.any() and not b.speed_conflict.any()
    assert np.isinf(b.heading_time_to_los_s).all() and np.isinf(b.speed_time_to_los_s).all()
    # the same intruder counted (valid forced): the rear one is a conflict for the present heading
    forced = bd.compute_bands(pos, psi, np.full(2, 2.0), np.zeros(2), ip, iv, np.ones((2, 1), bool), prof)
    assert forced.heading_conflict[0].any()


def test_head_on_intruder_blocks_the_present_heading_and_leaves_the_beam_free():
    prof = load_profile("agile")
    pos, psi, v = np.zeros((1, 2)), np.zeros(1), np.full(1, 2.0)
    ip, iv = np.array([[[10.0, 0.0]]]), np.array([[[-1.0, 0.0]]])  # head-on at the sensing range, closing at 3 m/s
    valid = in_view(pos, psi, v, ip, iv, prof)
    b = bd.compute_bands(pos, psi, v, np.zeros(1), ip, iv, valid, prof)
    h = np.degrees(b.headings_rad)
    at = lambda deg: int(np.argmin(np.abs(cf.wrap_angle(np.radians(h - deg)))))  # noqa: E731
    assert b.heading_conflict[0, at(0.0)]
    margin = bd.Manoeuvre.of(prof).margin_m  # continuous_margin: 5.9 mm here
    assert 0.005 < margin < 0.007
    assert b.heading_time_to_los_s[0, at(0.0)] == pytest.approx((10.0 - 3.0 - margin) / 3.0, abs=1e-9)  # straight on
    assert not b.heading_conflict[0, at(90.0)] and not b.heading_conflict[0, at(-90.0)]
    assert b.speed_conflict[0].all()  # no speed on the present heading avoids a head-on intruder
    bands_row = bd.contiguous_bands(b.headings_rad, b.heading_conflict[0], circular=True)
    red = [(lo, hi) for lo, hi, c in bands_row if c]
    assert len(red) == 1 and red[0][0] < 0.0 < red[0][1]  # one conflict band, around the present heading


def test_fuzzy_bands_resolves_and_its_numpy_reference_flies_the_same():
    from uav_fuzzy_sim.evaluation import encounters as enc
    from uav_fuzzy_sim.evaluation import montecarlo as mc
    prof = load_profile("agile")
    es = enc.generate(24, 9, prof)
    none = mc.run_set(es, "none", prof, chunk=24, progress=False)["min_sep_m"]
    res = mc.run_set(es, "fuzzy_bands", prof, chunk=24, progress=False)
    r_a = prof.guidance.r_a_m
    assert (res["min_sep_m"] < r_a).sum() < (none < r_a).sum() / 2
    short = enc.EncounterSet(**{**es.take(np.arange(4)).__dict__, "duration_s": 25.0})
    a = mc.run_set(short, "fuzzy_bands", prof, progress=False)
    b = mc.run_set(short, "fuzzy_bands", prof, progress=False, engine="reference")
    for k in mc.PER_ENCOUNTER:
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-6, err_msg=k)


def test_fuzzy_bands_hands_the_band_heading_to_the_cascade_and_the_speed_when_blocked():
    from dataclasses import replace as dc_replace

    from uav_fuzzy_nav.resolution import BandsResolution
    from uav_fuzzy_nav.guidance import INTRUDER, GuidanceState
    prof = load_profile("agile")
    ctrl = BandsResolution(prof)
    angles = scan_angles(prof.sensing)
    pos, psi, v, w = np.zeros((2, 2)), np.zeros(2), np.full(2, 2.0), np.zeros(2)
    # row 0: head-on at 10 m (free headings exist); row 1: an intruder 2.5 m ahead closing (nothing free)
    ip, iv = np.array([[[10.0, 0.0]], [[2.5, 0.0]]]), np.array([[[-1.0, 0.0]], [[-1.0, 0.0]]])
    vel = np.stack([v, np.zeros(2)], -1)
    det = detect(pos, vel, psi, np.full((2, len(angles)), np.inf), angles, ip, iv, prof.sensing, prof.guidance)
    wp, final = np.array([[50.0, 0.0]] * 2), np.zeros(2, bool)
    cmd, _ = ctrl.step(det, pos, psi, v, w, wp, final, GuidanceState.start(2, 1))
    assert (cmd.critical_kind == INTRUDER).all()
    b = bd.compute_bands(pos, psi, v, w, ip, iv, det.intruder_valid, prof)
    ch = bd.choose(b, psi, v, "max_separation")
    assert ch.heading_free.tolist() == [True, False]
    # the same cascade handed the band heading by hand gives the same turn
    res = det.intruder_resolution
    h = np.broadcast_to(ch.heading_rad[:, None], res.heading_rad.shape)
    side = np.where(ch.heading_rad >= 0, cf.ACW, cf.CW)[:, None]
    by_hand = dc_replace(det, intruder_resolution=cf.Resolution(h, h, np.ones_like(res.feasible_cw),
                                                                np.ones_like(res.feasible_cw), side, h))
    ref, _ = ctrl.cascade.step(by_hand, pos, psi, v, w, wp, final, GuidanceState.start(2, 1))
    assert cmd.omega_rad_s[0] == ref.omega_rad_s[0] and np.sign(cmd.omega_rad_s[0]) == np.sign(ch.heading_rad[0])
    assert cmd.v_m_s[0] == ref.v_m_s[0]  # a free heading: the cascade's speed (held)
    assert cmd.v_m_s[1] == ch.speed_m_s[1] != ref.v_m_s[1]  # blocked: the speed band's choice


def test_the_brute_force_comparison_sees_the_turn_rate_lag():
    """The same comparison with the lag's overshoot (tau_theta omega) left out of the brute
    force's command law: candidates then differ beyond the tolerance (the test can fail)."""
    *_, near, differ = compare("agile", 1, lag_overshoot=False)
    assert (differ & ~near).sum() >= 10, (differ & ~near).sum()



def continuous_flight(pos, psi, v, omega, targets, v_cmds, prof, step_s=2e-3):
    """Every candidate flown by the continuous-time vehicle, independently of the core: over each
    step of ``step_s`` (short against the lag) the turn rate follows the command exactly through
    tau_theta, the heading is the exact integral of that turn rate (not a trapezoid), the speed
    follows dv/dt = clip((v_c - v) / tau_v, +-a_max); the command steers the settling heading
    psi + tau_theta omega onto the target at the rate limit (the manoeuvre's law, in the limit of
    a short step). Yields (t, x, y) with x, y (E, C) from t = 0 to the look-ahead."""
    lim = prof.vehicle
    C = targets.shape[1]
    tau, h, w_max = lim.tau_theta_s, step_s, lim.omega_max_rad_s
    decay, decay_mid = np.exp(-h / tau), np.exp(-h / 2 / tau)
    x, y = np.repeat(pos[:, None, 0], C, 1), np.repeat(pos[:, None, 1], C, 1)
    heading, speed, rate = (np.repeat(a[:, None], C, 1) for a in (psi, v, omega))
    v_c = np.clip(v_cmds, lim.v_min_m_s, lim.v_max_m_s)
    for k in range(int(round(prof.guidance.lookahead_s / h)) + 1):
        yield k * h, x, y
        u = np.clip((targets - heading - tau * rate) / h, -w_max, w_max)
        accel = np.clip((v_c - speed) / lim.tau_v_s, -lim.a_max_m_s2, lim.a_max_m_s2)
        speed_new = np.clip(speed + accel * h, lim.v_min_m_s, lim.v_max_m_s)
        heading_mid = heading + u * h / 2 + (rate - u) * tau * (1 - decay_mid)
        x = x + h * 0.5 * (speed + speed_new) * np.cos(heading_mid)
        y = y + h * 0.5 * (speed + speed_new) * np.sin(heading_mid)
        heading = heading + u * h + (rate - u) * tau * (1 - decay)
        rate, speed = u + (rate - u) * decay, speed_new


def lag(profile, tau_theta_s):
    prof = load_profile(profile)
    return replace(prof, vehicle=replace(prof.vehicle, tau_theta_s=tau_theta_s))


@pytest.mark.parametrize("profile,tau_theta_s", [("agile", 0.3), ("agile", 1e-3)])
def test_no_free_candidate_loses_separation_in_continuous_time(profile, tau_theta_s):
    """The bands' independent continuous-time check, at Table 3's lag and at a lag near 0 (the
    DAIDALUS-like instant turn, where the trapezoid heading's half-step delay is largest): with
    ``continuous_margin: bound`` no candidate the bands read free comes within d_m in continuous
    time. Without the margin the lag-free case has free candidates that do (the check sees it)."""
    prof = lag(profile, tau_theta_s)
    rng = np.random.default_rng(7)
    E = 100
    pos, psi, v, omega, ip, iv = random_encounters(rng, E, prof)
    valid = in_view(pos, psi, v, ip, iv, prof)
    headings, speeds = bd.candidate_headings(prof), bd.candidate_speeds(prof)
    targets = np.concatenate([psi[:, None] + cf.wrap_angle(headings[None] - psi[:, None]),
                              np.repeat(psi[:, None], len(speeds), 1)], 1)
    v_cmds = np.concatenate([np.repeat(v[:, None], len(headings), 1), np.broadcast_to(speeds, (E, len(speeds)))], 1)
    d_min = np.full(targets.shape, np.inf)
    for t, x, y in continuous_flight(pos, psi, v, omega, targets, v_cmds, prof):
        q = ip + iv * t                                                             # (E, N, 2)
        d = np.hypot(x[:, :, None] - q[:, None, :, 0], y[:, :, None] - q[:, None, :, 1])
        d_min = np.minimum(d_min, np.where(valid[:, None, :], d, np.inf).min(axis=2))
    lost = d_min < prof.guidance.d_m_m

    def free(p):
        b = bd.compute_bands(pos, psi, v, omega, ip, iv, valid, p)
        return np.concatenate([~b.heading_conflict, ~b.speed_conflict], 1)
    with_margin = free(prof)
    assert not (with_margin & lost).any(), d_min[with_margin & lost] - prof.guidance.d_m_m
    assert 0.3 < with_margin.mean() < 0.95 and lost.any()
    if tau_theta_s < 0.01:
        without = free(replace(prof, bands=replace(prof.bands, continuous_margin="none")))
        assert (without & lost).any()  # the discrete model alone reads some of these free
        assert with_margin.sum() < without.sum()


@pytest.mark.parametrize("tau_theta_s", [0.3, 0.03, 1e-3])
def test_the_continuous_margin_bounds_how_far_the_prediction_strays(tau_theta_s):
    """bands.continuous_margin bounds the distance, at every step, between the predicted path
    (bands.propagate at the vehicle's dt) and the continuous-time flight of 40 random commands
    (heading and speed) from each of 30 random states, and is not loose by more than about 3x."""
    prof = lag("agile", tau_theta_s)
    lim = prof.vehicle
    rng = np.random.default_rng(11)
    pos, psi, v, omega, _, _ = random_encounters(rng, 30, prof)
    targets = psi[:, None] + rng.uniform(-np.pi, np.pi, (30, 40))
    v_cmds = rng.uniform(lim.v_min_m_s, lim.v_max_m_s, (30, 40))
    m = bd.Manoeuvre.of(replace(prof, bands=replace(prof.bands, continuous_margin="none")))
    predicted = bd.propagate(pos, psi, v, omega, targets, v_cmds, m)               # (E, C, K + 1, 2)
    every = int(round(lim.dt_s / 2e-3))
    worst = max(float(np.hypot(predicted[:, :, k // every, 0] - x, predicted[:, :, k // every, 1] - y).max())
                for k, (_, x, y) in enumerate(continuous_flight(pos, psi, v, omega, targets, v_cmds, prof))
                if k % every == 0)
    bound = bd.continuous_margin(lim.dt_s, lim.tau_theta_s, lim.omega_max_rad_s, lim.v_max_m_s)
    assert 0.3 * bound < worst <= bound
