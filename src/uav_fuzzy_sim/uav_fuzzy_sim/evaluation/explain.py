"""One encounter at a time: what the own-ship saw and did, step by step, and why it lost
separation (no ROS). For studying a Monte Carlo's losses one by one.

``trace`` flies one encounter of a set through ``closed_loop_step`` with the numpy reference of
every stage (the compiled runs give the same separation: tested) and records, at every step, the
true states, what the detection saw of the intruder (``sensed``: inside the field of regard and
the sensing range, the sensor's rule on the true geometry; ``in_play``: what the detection
considered, which includes a remembered intruder, ``perception.remember``; its relative bearing,
d_c, tau) and the command. ``diagnose`` reduces a trace to the facts that name a loss's cause: the
minimum separation and when, whether the intruder was sensed then, when and at which relative
bearing it was last sensed, how often it went in and out of view, and the mode at the loss.

    python -m uav_fuzzy_sim.evaluation.explain --study-set test --profile paper --induced
    python -m uav_fuzzy_sim.evaluation.explain --generate 2000 --seed 7 --index 17 --csv out.csv

``--induced`` flies the whole set with the controller and with ``none`` (the Monte Carlo's
compiled runner) and diagnoses every induced loss of separation (below r_a where straight
flight stays above it).
"""
from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uav_fuzzy_nav.guidance import CRUISE
from uav_fuzzy_nav.perception import in_field_of_regard
from uav_fuzzy_nav.profile import Profile, load_profile, with_cruise_speed
from uav_fuzzy_nav.resolution.registry import CONTROLLERS, make_controller

from ..sim import engines
from ..sim.dynamics import UAVState
from ..sim.loop import closed_loop_step, start_state
from ..sim.world import World
from . import encounters as enc

COLUMNS = ("t_s", "x_m", "y_m", "psi_deg", "v_m_s", "omega_deg_s", "sep_m", "mode", "v_cmd_m_s", "omega_cmd_deg_s",
           "direction", "sensed", "in_play", "rel_bearing_deg", "d_c_m", "tau_s")


@dataclass(frozen=True)
class Diagnosis:
    """The facts of one encounter's closest approach (``diagnose``)."""

    index: int
    min_sep_m: float
    t_min_s: float
    in_view_at_min: bool
    mode_at_min: int
    last_in_view_s: float          # how long before the closest approach it was last in view (inf: never)
    last_rel_bearing_deg: float    # its relative bearing then (NaN: never in view)
    view_changes: int              # how often it went into or out of view up to the closest approach
    cause: str

    def line(self) -> str:
        return (f"#{self.index}: min sep {self.min_sep_m:.3f} m at t {self.t_min_s:.2f} s, "
                f"{'sensed' if self.in_view_at_min else 'not sensed'}, mode {'CRUISE' if self.mode_at_min == CRUISE else self.mode_at_min}; "
                f"last sensed {self.last_in_view_s:.2f} s before at relative bearing {self.last_rel_bearing_deg:.1f} deg; "
                f"{self.view_changes} view changes: {self.cause}")


def trace(es: enc.EncounterSet, index: int, controller: str, profile: Profile) -> dict[str, np.ndarray]:
    """Per step of encounter ``index`` (single intruder: the first), the ``COLUMNS``."""
    one = es.take(np.array([index]))
    ctrl = make_controller(controller, profile)
    dt = ctrl.profile.vehicle.dt_s
    state = start_state(UAVState.make(np.zeros(1), np.zeros(1), np.zeros(1), np.full(1, one.own_speed_m_s)),
                        one.route_end[None], one.intruder_p0.shape[1])
    eng, world = engines.engine("reference"), World()
    rows = []
    for k in range(int(round(one.duration_s / dt))):
        p, v = enc.intruder_track(one, k * dt)
        u = state.uav
        sep = float(np.hypot(*(p[0, 0] - u.position[0])))
        rel = p[0, 0] - u.position[0]
        sensed = bool(in_field_of_regard(np.arctan2(rel[1], rel[0]) - u.psi_rad[0], np.hypot(*rel),
                                         ctrl.profile.sensing))
        state, rec = closed_loop_step(state, world, ctrl, p, v, engine=eng)
        d, c = rec.detection, rec.command
        rows.append((k * dt, u.x_m[0], u.y_m[0], np.degrees(u.psi_rad[0]), u.v_m_s[0], np.degrees(u.omega_rad_s[0]),
                     sep, int(c.mode[0]), c.v_m_s[0], np.degrees(c.omega_rad_s[0]), int(c.direction[0]),
                     sensed, bool(d.intruder_valid[0, 0]), np.degrees(np.arctan2(rel[1], rel[0]) - u.psi_rad[0]),
                     d.intruder_metrics.d_c_m[0, 0], d.intruder_metrics.tau_s[0, 0]))
    cols = list(zip(*rows))
    return {name: np.asarray(col) for name, col in zip(COLUMNS, cols)}


def diagnose(tr: dict[str, np.ndarray], index: int, profile: Profile) -> Diagnosis:
    """The closest approach of a trace and the cause it points to."""
    k = int(np.argmin(tr["sep_m"]))
    seen = tr["sensed"][: k + 1].astype(bool)
    in_play = tr.get("in_play", tr["sensed"])[: k + 1].astype(bool)
    last = np.flatnonzero(seen)
    changes = int(np.sum(seen[1:] != seen[:-1]))
    if not len(last):
        return Diagnosis(index, float(tr["sep_m"][k]), float(tr["t_s"][k]), False, int(tr["mode"][k]), np.inf,
                         np.nan, changes, "never in view before the closest approach")
    j = last[-1]
    bearing = float((tr["rel_bearing_deg"][j] + 180.0) % 360.0 - 180.0)
    edge = abs(abs(bearing) - np.degrees(profile.sensing.half_for_rad)) < 1.0
    if seen[k]:
        cause = "in view at the closest approach: the resolution did not keep r_a"
    elif in_play[k]:
        cause = "remembered (out of view, coasted) at the closest approach: the resolution did not keep r_a"
    elif edge and in_play[j:].any() and (~in_play[j:]).any() and profile.guidance.intruder_memory_s > 0:
        cause = (f"left the field of regard through its edge and stayed out of view longer than the "
                 f"{profile.guidance.intruder_memory_s:g} s memory")
    elif edge:
        cause = ("left the field of regard through its edge into the blind sector behind, and the "
                 "own-ship, no longer avoiding what it could not see, closed on it")
    else:
        cause = "out of view at the closest approach (not through the field of regard's edge: range)"
    return Diagnosis(index, float(tr["sep_m"][k]), float(tr["t_s"][k]), bool(seen[k]), int(tr["mode"][k]),
                     float(tr["t_s"][k] - tr["t_s"][j]), bearing, changes, cause)


def induced(es: enc.EncounterSet, controller: str, profile: Profile, workers: int = 1) -> np.ndarray:
    """Indices of the encounters the controller loses r_a in while straight flight does not."""
    from .montecarlo import run_set
    r_a = profile.guidance.r_a_m
    own = run_set(es, controller, profile, workers=workers, progress=False)["min_sep_m"]
    ref = run_set(es, "none", profile, workers=workers, progress=False)["min_sep_m"]
    return np.flatnonzero((own < r_a) & (ref >= r_a))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.evaluation.explain",
                                     description=__doc__.splitlines()[0])
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--generate", type=int, default=2000, metavar="N", help="encounters (encounters.generate)")
    src.add_argument("--encounters", metavar="FILE", help="an encounter-set YAML (encounters.save)")
    src.add_argument("--study-set", metavar="NAME", help="one of the study's sets with its default size and seed "
                     "(train, train_nuisance, test, test_nuisance, test_shaped)")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--profile", default="agile")
    parser.add_argument("--controller", default="fuzzy_manoeuvre", choices=list(CONTROLLERS))
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--index", type=int, nargs="+", help="encounters to trace")
    what.add_argument("--induced", action="store_true", help="every induced loss of separation of the set")
    parser.add_argument("--csv", metavar="FILE", help="the trace of the (first) traced encounter, per step")
    parser.add_argument("--workers", type=int, default=2, help="for --induced's runs")
    return parser


def load_set(args: argparse.Namespace, base: Profile) -> tuple[enc.EncounterSet, Profile]:
    """The set and the profile at its own-ship's cruise speed."""
    if args.study_set:
        from . import study
        specs = {s.name: s for group in study.sets(study.build_parser().parse_args([])) for s in group}
        if args.study_set not in specs:
            raise ValueError(f"--study-set: no set {args.study_set!r}; the study's: {', '.join(specs)}")
        spec = specs[args.study_set]
        return spec.generate(base), with_cruise_speed(base, spec.own_speed_m_s)
    es = enc.load(args.encounters) if args.encounters else enc.generate(args.generate, args.seed, base)
    return es, with_cruise_speed(base, es.own_speed_m_s)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        base = load_profile(args.profile)
        es, profile = load_set(args, base)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.index and not all(0 <= i < len(es) for i in args.index):
        print(f"error: --index: the set has encounters 0..{len(es) - 1}", file=sys.stderr)
        return 2
    picks = args.index if args.index else induced(es, args.controller, profile, args.workers).tolist()
    print(f"{args.controller} under {args.profile} ({len(es)} encounters): "
          + (f"{len(picks)} induced losses of separation" if args.induced else f"tracing {len(picks)}"))
    flown = make_controller(args.controller, profile).profile  # the stage's own (fuzzy_manoeuvre: the tuned one)
    for n, i in enumerate(picks):
        tr = trace(es, i, args.controller, profile)
        print(f"angle {es.angle_deg[i, 0]:.1f} deg, speed ratio {es.speed_ratio[i, 0]:.2f}, miss {es.miss_m[i, 0]:.3f} m, "
              f"CPA {es.t_cpa_s[i, 0]:.1f} s")
        print("  " + diagnose(tr, i, flown).line())
        if args.csv and n == 0:
            try:
                Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
                with open(args.csv, "w", newline="") as f:
                    w = csv.writer(f)
                    w.writerow(COLUMNS)
                    w.writerows(zip(*(tr[c] for c in COLUMNS)))
            except OSError as exc:
                print(f"error: --csv: {exc}", file=sys.stderr)
                return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
