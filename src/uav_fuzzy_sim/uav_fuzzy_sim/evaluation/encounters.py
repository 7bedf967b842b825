"""Seeded encounter sets for Monte Carlo safety evaluation, stored as YAML so a set can be shared
and rerun.

Own-ship: from the origin eastbound (ENU, psi = 0) at the profile's cruise speed on a straight
mission. Each intruder flies a straight line set by its *unmitigated* closest approach to the
own-ship's straight path: encounter angle (intruder course relative to own course: 0 overtaking,
180 head-on), speed ratio v_a / v_u, signed miss distance at the CPA (left positive), and the
time of that CPA. Optional fields of random static squares beside the route (|y| >= 2.5 m)
are shared by groups of encounters so that each group still runs as one batch.

``classification.classify`` labels each encounter *resolvable* when some manoeuvre of a small
family flown by the Table 3 vehicle, starting when the intruder first enters the field of regard
and the sensing range on the unmitigated paths, keeps the separation at or above a threshold.

*Equipped* intruders (``montecarlo --intruder-controller``) fly the same encounters with an
avoidance stack of their own. Their vehicle (``intruder_vehicle``) is the own-ship's with its top
speed at the intruder's speed (it cruises at its top speed, as the own-ship does: cruise = v_max
in both profiles); their stack is configured for that speed to within ``STACK_SPEED_STEP_M_S``
(``intruder_stack``); their mission (``course_waypoints``) is one waypoint far along the initial
velocity. Flown by U_I alone (controller ``none``), such an intruder keeps exactly its
unmitigated straight line. A set can record the controllers its intruders are meant to be
equipped with (``intruder_controllers``, a default for the command line).

*Manoeuvring* intruders (``generate(manoeuvring=True)``, ``montecarlo --manoeuvring``) leave that
straight line near their CPA: each flies one manoeuvre (``IntruderManoeuvres``; a turn of up to
90 deg or a speed change, ``sim.intruder_motion``), so the detector's straight-line prediction
meets what it cannot predict. ``intruder_track`` gives every runner the same true track.

A set may carry an importance *weight* per encounter (``EncounterSet.weight``; ``weight:`` in
the file, on every encounter or none), when it was not drawn from the distribution it stands
for; ``generate(importance_miss_m=...)`` draws such a set (``draw_importance_miss``). Every rate
is then weighted (``statistics``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uav_fuzzy_nav.resolution import CONTROLLERS
from uav_fuzzy_nav.configio import SAFE_LOADER, ConfigError, finite_number as _num
from uav_fuzzy_nav.profile import Profile, VehicleLimits, with_cruise_speed

from ..sim.world import Polygon
from .manoeuvring import IntruderManoeuvres, draw_manoeuvres, intruder_track, load_manoeuvre, manoeuvre_doc

#: encounter classes by intruder course relative to own course (deg, ranges on [0, 360))
CLASSES: dict[str, tuple[tuple[float, float], ...]] = {
    "head_on": ((165.0, 195.0),),
    "crossing": ((60.0, 120.0), (240.0, 300.0)),
    "converging": ((15.0, 60.0), (120.0, 165.0), (195.0, 240.0), (300.0, 345.0)),
    "overtaking": ((-15.0, 15.0),),
}
_MIN_REL_SPEED = 0.2  # m/s: below it the CPA time is ill-defined; such draws are redrawn


@dataclass(frozen=True)
class EncounterSet:
    """Arrays over E encounters and N intruders each (SI units, ENU, map frame)."""

    seed: int
    own_speed_m_s: float
    duration_s: float
    kind: np.ndarray          # (E,) class names
    angle_deg: np.ndarray     # (E, N) intruder course relative to own course
    speed_ratio: np.ndarray   # (E, N)
    miss_m: np.ndarray        # (E, N) signed unmitigated miss distance
    t_cpa_s: np.ndarray       # (E, N)
    intruder_p0: np.ndarray   # (E, N, 2) positions at t = 0
    intruder_v: np.ndarray    # (E, N, 2)
    field: np.ndarray         # (E,) index into fields, -1 for open air
    fields: tuple[tuple[Polygon, ...], ...] = ()
    #: controllers the intruders are meant to be equipped with (``montecarlo --intruder-controller``'s
    #: default for this set); empty: unequipped (straight lines) only
    intruder_controllers: tuple[str, ...] = ()
    #: each intruder's manoeuvre near its CPA; None: every intruder flies straight
    manoeuvres: IntruderManoeuvres | None = None
    #: (E,) importance weight of each encounter when the set was not drawn from the distribution
    #: it stands for (true density / sampling density, any scale; ``statistics``); None: each once
    weight: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.kind)

    def take(self, idx) -> "EncounterSet":
        """The encounters ``idx`` (index array or slice), same fields and settings."""
        return replace(self, kind=self.kind[idx], angle_deg=self.angle_deg[idx], speed_ratio=self.speed_ratio[idx],
                       miss_m=self.miss_m[idx], t_cpa_s=self.t_cpa_s[idx], intruder_p0=self.intruder_p0[idx],
                       intruder_v=self.intruder_v[idx], field=self.field[idx],
                       manoeuvres=self.manoeuvres.take(idx) if self.manoeuvres is not None else None,
                       weight=self.weight[idx] if self.weight is not None else None)

    @property
    def route_end(self) -> np.ndarray:
        """A waypoint far beyond where the own-ship gets in ``duration_s``."""
        return np.array([self.own_speed_m_s * self.duration_s + 50.0, 0.0])

    @property
    def intruder_speed_m_s(self) -> np.ndarray:
        """(E, N) the intruders' unmitigated ground speeds."""
        return np.linalg.norm(self.intruder_v, axis=-1)


def course_waypoints(es: EncounterSet, beyond_m: float = 50.0) -> np.ndarray:
    """(E, N, 2) an equipped intruder's mission: one waypoint on its initial velocity, ``beyond_m``
    past where it gets in ``duration_s`` (never reached, so U_I never slows for it)."""
    speed = es.intruder_speed_m_s[..., None]
    return es.intruder_p0 + es.intruder_v / speed * (speed * es.duration_s + beyond_m)


#: an equipped intruder's stack is configured for its speed rounded up to this grid (m/s), so that
#: a batch needs one controller per grid value, not one per vehicle (docs/evaluation.md "Safety")
STACK_SPEED_STEP_M_S = 0.1


def intruder_vehicle(profile: Profile, speed_m_s: float) -> VehicleLimits:
    """The vehicle of an equipped intruder flying at ``speed_m_s`` (0.5-1.5 x own speed, which can
    be outside the profile's v_min..v_max): the profile's, with v_max at that speed (its cruise,
    as cruise = v_max for the own-ship) and v_min lowered to it if it is slower. U_I's speed
    command toward the cruise speed then holds exactly that speed."""
    speed = float(speed_m_s)
    return replace(profile.vehicle, v_min_m_s=min(profile.vehicle.v_min_m_s, speed), v_max_m_s=speed)


def intruder_stack(profile: Profile, speed_m_s: float, step_m_s: float = STACK_SPEED_STEP_M_S) -> Profile:
    """The profile an equipped intruder's avoidance stack is configured with: ``profile`` with cruise
    speed and v_max at ``speed_m_s`` rounded up to the ``step_m_s`` grid (at most one step above
    its vehicle's top speed, which clips it) and v_min lowered to that if needed; sensing,
    detection and guidance unchanged."""
    speed = float(speed_m_s)
    top = max(speed, math.ceil(round(speed / step_m_s, 9)) * step_m_s)
    vehicle = replace(profile.vehicle, v_min_m_s=min(profile.vehicle.v_min_m_s, top), v_max_m_s=top)
    return with_cruise_speed(replace(profile, vehicle=vehicle), top)


def intruder_states(angle_deg, speed_ratio, miss_m, t_cpa_s, own_speed):
    """Intruder start positions and velocities giving the requested unmitigated CPA."""
    a = np.radians(angle_deg)
    v_a = (speed_ratio * own_speed)[..., None] * np.stack([np.cos(a), np.sin(a)], -1)
    v_u = np.array([own_speed, 0.0])
    v_rel = v_a - v_u  # intruder relative to own-ship
    n = np.stack([-v_rel[..., 1], v_rel[..., 0]], -1) / np.linalg.norm(v_rel, axis=-1, keepdims=True)
    n = np.where(n[..., 1:2] < 0, -n, n)  # perpendicular pointing left (+y) so that miss > 0 is left
    own_at_cpa = np.stack([own_speed * t_cpa_s, np.zeros_like(t_cpa_s)], -1)
    p0 = own_at_cpa + miss_m[..., None] * n - v_a * t_cpa_s[..., None]
    return p0, v_a


def generate(n: int, seed: int, profile: Profile, intruders: int = 1, classes: tuple[str, ...] = tuple(CLASSES),
             miss_m: tuple[float, float] = (-2.0, 2.0), speed_ratio: tuple[float, float] = (0.5, 1.5),
             t_cpa_s: tuple[float, float] = (15.0, 30.0), fields: int = 0, obstacles_per_field: int = 4,
             tail_s: float = 15.0, manoeuvring: bool = False, importance_miss_m: float | None = None) -> EncounterSet:
    """``n`` encounters drawn uniformly: class, angle within the class, speed ratio, miss, CPA time.
    ``manoeuvring``: every intruder also flies one manoeuvre near its CPA (``draw_manoeuvres``,
    from a stream of its own: the encounters are those of the same seed without manoeuvres).
    ``importance_miss_m``: the miss distances are drawn instead from a normal of that sigma
    about 0, truncated to ``miss_m``, so that close encounters (the rare NMACs) are sampled more,
    and each encounter carries the importance weight that makes every rate that of the uniform
    draw (``draw_importance_miss``; its own stream: everything else is the uniform set's)."""
    for c in classes:
        if c not in CLASSES:
            raise ValueError(f"unknown encounter class {c!r}; choose from {', '.join(CLASSES)}")
    if n < 1 or intruders < 1:
        raise ValueError("n and intruders must be >= 1")
    rng = np.random.default_rng(seed)
    own = profile.guidance.cruise_speed_m_s
    kind = np.array([classes[i] for i in rng.integers(0, len(classes), n)])
    shape = (n, intruders)
    angle = np.empty(shape)
    ratio = rng.uniform(*speed_ratio, shape)
    for e in range(n):
        ranges = CLASSES[kind[e]]
        for j in range(intruders):
            while True:
                lo, hi = ranges[rng.integers(0, len(ranges))]
                angle[e, j] = rng.uniform(lo, hi) % 360.0
                a = math.radians(angle[e, j])
                if math.hypot(ratio[e, j] * own * math.cos(a) - own, ratio[e, j] * own * math.sin(a)) >= _MIN_REL_SPEED:
                    break
                ratio[e, j] = rng.uniform(*speed_ratio)
    miss = rng.uniform(*miss_m, shape)
    weight = None
    if importance_miss_m is not None:
        miss, weight = draw_importance_miss(np.random.default_rng([seed, 2]), shape, miss_m, importance_miss_m)
    t_cpa = rng.uniform(*t_cpa_s, shape)
    p0, v_a = intruder_states(angle, ratio, miss, t_cpa, own)
    duration = float(t_cpa_s[1] + tail_s)
    field_sets = []
    for _ in range(fields):
        obs = []
        for k in range(obstacles_per_field):
            cx = rng.uniform(8.0, own * duration)
            cy = rng.choice([-1.0, 1.0]) * rng.uniform(4.0, 12.0)
            half = rng.uniform(1.0, 1.5)
            rot = rng.uniform(0, np.pi / 2)
            sq = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
            c, s = math.cos(rot), math.sin(rot)
            obs.append(Polygon(f"f{len(field_sets)}_o{k}", sq @ np.array([[c, s], [-s, c]]) + [cx, cy]))
        field_sets.append(tuple(obs))
    field = rng.integers(0, fields, n) if fields else np.full(n, -1)
    manoeuvres = (draw_manoeuvres(np.random.default_rng([seed, 1]), t_cpa, ratio * own, profile.vehicle.omega_max_rad_s)
                  if manoeuvring else None)
    return EncounterSet(seed, own, duration, kind, angle, ratio, miss, t_cpa, p0, v_a, field, tuple(field_sets),
                        manoeuvres=manoeuvres, weight=weight)


def draw_importance_miss(rng: np.random.Generator, shape: tuple[int, int], miss_m: tuple[float, float],
                         sigma_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(miss (E, N), weight (E,)): misses from a normal N(0, sigma) truncated to ``miss_m``
    (by rejection), and per encounter the product over its intruders of uniform density /
    sampling density, scaled to mean 1."""
    lo, hi = miss_m
    if not (math.isfinite(sigma_m) and sigma_m > 0) or not lo < hi:
        raise ValueError(f"importance sampling of the miss needs sigma > 0 and LO < HI, got {sigma_m!r}, {miss_m!r}")
    mass = 0.5 * (math.erf(hi / (sigma_m * math.sqrt(2))) - math.erf(lo / (sigma_m * math.sqrt(2))))
    if mass < 1e-3:
        raise ValueError(f"importance sampling of the miss: N(0, {sigma_m}) puts {mass:.2g} of its mass in {miss_m}")
    miss = np.full(shape, np.nan)
    while np.isnan(miss).any():
        todo = np.isnan(miss)
        draw = rng.normal(0.0, sigma_m, int(todo.sum()))
        miss[todo] = np.where((draw >= lo) & (draw <= hi), draw, np.nan)
    q = np.exp(-0.5 * (miss / sigma_m) ** 2) / (sigma_m * math.sqrt(2 * math.pi)) / mass
    weight = np.prod((1.0 / (hi - lo)) / q, axis=1)
    return miss, weight / weight.mean()


def save(es: EncounterSet, path: str | Path) -> None:
    doc = {"format": "uav_fuzzy_nav encounter set v1", "seed": es.seed, "own_speed_m_s": es.own_speed_m_s,
           "duration_s": es.duration_s,
           "fields": [[{"name": p.name, "vertices": p.vertices.tolist()} for p in f] for f in es.fields],
           "encounters": [{"kind": str(es.kind[e]), "field": int(es.field[e]),
                           **({"weight": float(es.weight[e])} if es.weight is not None else {}),
                           "intruders": [{"angle_deg": float(es.angle_deg[e, j]), "speed_ratio": float(es.speed_ratio[e, j]),
                                          "miss_m": float(es.miss_m[e, j]), "t_cpa_s": float(es.t_cpa_s[e, j]),
                                          **manoeuvre_doc(es.manoeuvres, e, j)}
                                         for j in range(es.angle_deg.shape[1])]}
                          for e in range(len(es))]}
    if es.intruder_controllers:
        doc["intruder_controllers"] = list(es.intruder_controllers)
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False, width=120))


def load(path: str | Path) -> EncounterSet:
    """Read a set written by ``save``; ConfigError naming the file and key on a bad one."""
    path = Path(path)
    try:
        doc = yaml.load(path.read_text(), Loader=SAFE_LOADER)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read encounter set: {exc}") from exc
    where = str(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("encounters"), list) or not doc["encounters"]:
        raise ConfigError(f"{where}.encounters: missing or empty list")
    own = _num(doc, "own_speed_m_s", where)
    duration = _num(doc, "duration_s", where)
    fields = []
    for i, f in enumerate(doc.get("fields") or []):
        try:
            fields.append(tuple(Polygon(str(p["name"]), np.array(p["vertices"], dtype=float)) for p in f))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where}.fields[{i}]: bad polygon: {exc}") from exc
    rows = doc["encounters"]
    n_int = None
    kind, fld, mans, cols = [], [], [], {k: [] for k in ("angle_deg", "speed_ratio", "miss_m", "t_cpa_s")}
    weights = _weights(rows, where)
    for e, enc in enumerate(rows):
        w = f"{where}.encounters[{e}]"
        ints = enc.get("intruders") if isinstance(enc, dict) else None
        if not isinstance(ints, list) or not ints:
            raise ConfigError(f"{w}.intruders: missing or empty list")
        if n_int is None:
            n_int = len(ints)
        elif len(ints) != n_int:
            raise ConfigError(f"{w}.intruders: every encounter must have {n_int} intruders")
        k = enc.get("kind", "")
        if k not in CLASSES:
            raise ConfigError(f"{w}.kind: must be one of {', '.join(CLASSES)}, got {k!r}")
        kind.append(k)
        f = enc.get("field", -1)
        if not isinstance(f, int) or not -1 <= f < len(fields):
            raise ConfigError(f"{w}.field: must be -1 or an index below {len(fields)}, got {f!r}")
        fld.append(f)
        for key in cols:
            cols[key].append([_num(i, key, f"{w}.intruders[{j}]") for j, i in enumerate(ints)])
        mans.append([load_manoeuvre(i, f"{w}.intruders[{j}]", own) for j, i in enumerate(ints)])
    arr = {k: np.array(v) for k, v in cols.items()}
    p0, v_a = intruder_states(arr["angle_deg"], arr["speed_ratio"], arr["miss_m"], arr["t_cpa_s"], own)
    if not np.all(np.isfinite(p0)):
        raise ConfigError(f"{where}: an intruder has no defined CPA (relative speed zero)")
    m = np.array(mans, dtype=float)  # (E, N, 4)
    manoeuvres = IntruderManoeuvres(*np.moveaxis(m, -1, 0)) if np.any(m[..., 1] > 0) else None
    return EncounterSet(int(doc.get("seed", -1)), own, duration, np.array(kind), arr["angle_deg"],
                        arr["speed_ratio"], arr["miss_m"], arr["t_cpa_s"], p0, v_a, np.array(fld), tuple(fields),
                        _controller_names(doc.get("intruder_controllers", []), f"{where}.intruder_controllers"),
                        manoeuvres, weights)


def _weights(rows: list, where: str) -> np.ndarray | None:
    """The encounters' optional ``weight`` keys: on every encounter or on none, each finite and
    >= 0, not all zero."""
    has = [isinstance(r, dict) and "weight" in r for r in rows]
    if not any(has):
        return None
    if not all(has):
        raise ConfigError(f"{where}.encounters[{has.index(False)}].weight: missing (a set weights every "
                          f"encounter or none)")
    w = np.array([_num(r, "weight", f"{where}.encounters[{e}]") for e, r in enumerate(rows)])
    if np.any(w < 0):
        raise ConfigError(f"{where}.encounters[{int(np.argmax(w < 0))}].weight: must be >= 0, got {w[w < 0][0]!r}")
    if not np.any(w > 0):
        raise ConfigError(f"{where}.encounters[*].weight: all zero")
    return w


def _controller_names(value: Any, where: str) -> tuple[str, ...]:
    """The ``intruder_controllers`` key: a list of ``CONTROLLERS`` names (or absent)."""
    if value is None:
        return ()
    if not isinstance(value, list):
        raise ConfigError(f"{where}: must be a list of controller names, got {value!r}")
    for i, name in enumerate(value):
        if not isinstance(name, str) or name not in CONTROLLERS:
            raise ConfigError(f"{where}[{i}]: must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    return tuple(value)
