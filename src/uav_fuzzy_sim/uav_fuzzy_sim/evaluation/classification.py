"""Which encounters some avoidance could have resolved: ``classify``.

An encounter is *resolvable* when some manoeuvre of a small family (``manoeuvre_family``) flown
by the Table 3 vehicle, starting when the intruder first enters the field of regard and the
sensing range on the unmitigated paths (``first_seen``), keeps every intruder at or above a
threshold until the last CPA + 5 s. Static obstacles are not considered. The report splits its
outcomes by this label, so that a controller is not blamed for encounters no manoeuvre saves.

The search over the family is the cost of a Monte Carlo run's classification: the numpy
``reference`` steps every encounter x manoeuvre together to the end; the ``compiled`` kernel
(``sim.compiled.resolving_manoeuvre``) flies them one by one, abandons a manoeuvre at its first
step inside the threshold and stops at the first that resolves. Both give the first resolving
manoeuvre of the family (tested).
"""
from __future__ import annotations

import numpy as np

from uav_fuzzy_nav.jit import AVAILABLE
from uav_fuzzy_nav.perception import in_field_of_regard
from uav_fuzzy_nav.profile import Profile

from ..sim import compiled
from ..sim.dynamics import UAVState, step
from .encounters import EncounterSet
from .manoeuvring import intruder_track

ENGINES = ("compiled", "reference")


def _times(es: EncounterSet, profile: Profile) -> np.ndarray:
    """The step times up to the block's last CPA + 5 s."""
    return np.arange(0.0, float(es.t_cpa_s.max()) + 5.0, profile.vehicle.dt_s)


def _unmitigated_relative(es: EncounterSet, t: np.ndarray) -> np.ndarray:
    """(T, E, N, 2): every intruder's true position relative to the own-ship's straight path."""
    own = np.stack([es.own_speed_m_s * t, np.zeros_like(t)], -1)  # (T, 2)
    return intruder_track(es, t[:, None, None])[0] - own[:, None, None, :]


def first_seen(es: EncounterSet, profile: Profile) -> np.ndarray:
    """(E, N): first time each intruder is inside the field of regard and range on the
    unmitigated paths (inf if never before its CPA + 5 s)."""
    t = _times(es, profile)
    return _first_seen(es, profile, t, _unmitigated_relative(es, t))


def _first_seen(es: EncounterSet, profile: Profile, t: np.ndarray, rel: np.ndarray) -> np.ndarray:
    rng = np.linalg.norm(rel, axis=-1)
    seen = in_field_of_regard(np.arctan2(rel[..., 1], rel[..., 0]), rng, profile.sensing)
    seen &= t[:, None, None] <= es.t_cpa_s[None] + 5.0
    return np.where(seen.any(axis=0), t[np.argmax(seen, axis=0)], np.inf)


def manoeuvre_family(profile: Profile) -> list[tuple[float, float, float]]:
    """(turn rate rad/s, turn duration s, speed command m/s): straight flight, and turns either
    way at 1/2 and the full rate for 1, 2, 4, 8 s or to the end, at v_min and v_max."""
    lim = profile.vehicle
    fam = [(0.0, 0.0, profile.guidance.cruise_speed_m_s), (0.0, 0.0, lim.v_min_m_s), (0.0, 0.0, lim.v_max_m_s)]
    for w in (-1.0, -0.5, 0.5, 1.0):
        for dur in (1.0, 2.0, 4.0, 8.0, np.inf):
            for v in (lim.v_min_m_s, lim.v_max_m_s):
                fam.append((w * lim.omega_max_rad_s, dur, v))
    return fam


def classify(es: EncounterSet, profile: Profile, threshold_m: float, block: int = 2000,
             engine: str = "compiled") -> dict[str, np.ndarray]:
    """Per encounter: ``t_seen_s`` (first intruder seen), ``unmitigated_min_sep_m``,
    ``resolving_manoeuvre`` (the index in ``manoeuvre_family`` of the first manoeuvre, started at
    t_seen, that keeps every intruder at >= ``threshold_m``; -1 if none) and ``resolvable``. ``block`` encounters at a
    time (memory stays flat; each encounter's result does not depend on the others). ``engine``:
    ``compiled`` (the reference where numba is missing) or ``reference``."""
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose from {', '.join(ENGINES)}")
    search = _search_compiled if engine == "compiled" and AVAILABLE else _search_reference
    parts = [_classify_block(es.take(slice(i, i + block)), profile, threshold_m, search)
             for i in range(0, len(es), block)]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _classify_block(es: EncounterSet, profile: Profile, threshold_m: float, search) -> dict[str, np.ndarray]:
    t = _times(es, profile)
    rel = _unmitigated_relative(es, t)
    t_seen = _first_seen(es, profile, t, rel).min(axis=1)
    unmitigated = np.linalg.norm(rel, axis=-1).min(axis=(0, 2))
    fam = np.array(manoeuvre_family(profile), dtype=float)
    t_last = es.t_cpa_s.max(axis=1) + 5.0
    found = search(es, profile, t, t_seen, t_last, fam, threshold_m)  # never seen (inf): no manoeuvre
    return {"t_seen_s": t_seen, "unmitigated_min_sep_m": unmitigated, "resolving_manoeuvre": found,
            "resolvable": found >= 0}


def _search_compiled(es, profile, t, start, t_last, fam, threshold_m) -> np.ndarray:
    track = np.ascontiguousarray(intruder_track(es, t[:, None, None])[0], dtype=float)  # (T, E, N, 2)
    return compiled.resolving_manoeuvre(t, start, t_last, float(es.own_speed_m_s), track, fam, float(threshold_m),
                                        compiled.dynamics_params(profile.vehicle))


def _search_reference(es, profile, t, start, t_last, fam, threshold_m) -> np.ndarray:
    """Every encounter x manoeuvre stepped together with ``dynamics.step``."""
    E, M = len(es), len(fam)
    B = E * M
    st = UAVState.make(np.zeros(B), np.zeros(B), np.zeros(B), np.full(B, es.own_speed_m_s))
    t0 = np.repeat(start, M)
    w_cmd, dur_b, v_cmd = np.tile(fam[:, 0], E), np.tile(fam[:, 1], E), np.tile(fam[:, 2], E)
    min_sep = np.full(B, np.inf)
    t_last_b = np.repeat(t_last, M)
    for tk in t:
        live = tk <= t_last_b
        pk = np.repeat(intruder_track(es, tk)[0], M, axis=0)  # (E * M, N, 2): the same intruders for every manoeuvre
        d = np.linalg.norm(pk - st.position[:, None, :], axis=-1).min(axis=1)
        min_sep = np.where(live, np.minimum(min_sep, d), min_sep)
        after = tk >= t0
        turning = after & (tk < t0 + dur_b)
        st = step(st, np.where(after, v_cmd, es.own_speed_m_s), np.where(turning, w_cmd, 0.0), profile.vehicle)
    ok = min_sep.reshape(E, M) >= threshold_m
    return np.where(ok.any(axis=1), np.argmax(ok, axis=1), -1)
