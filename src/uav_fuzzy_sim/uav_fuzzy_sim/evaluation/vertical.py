"""A Monte Carlo with vertical geometry: what altitude changes (no ROS).

Open-air encounters of ``encounters.generate`` get a vertical geometry. Each intruder has a
vertical miss at its horizontal CPA (uniform within +-``h_cpa_max_m``) and a vertical rate (level
with probability ``level_fraction``, else uniform within +-``vz_max_m_s``). The own-ship holds
its altitude, z = 0, as the altitude hold keeps it with no disturbance. Each set is flown three
times by the closed loop (``sim.loop.closed_loop_step``, compiled stages):

* ``unequipped``: no avoidance (``none``), the reference of the risk ratio;
* ``planar``: the controller with every intruder taken as co-altitude (the stack before altitude);
* ``vertical``: the controller with the detector's vertical test (``perception.with_vertical``).

From the truth of every step: a near mid-air collision is a cylinder, horizontal distance
below ``nmac_m`` and vertical below ``nmac_h_m``; a loss of separation likewise with r_a and
``los_h_m``. Reported per run:

* p_nmac, p_los, and the risk ratio against the unequipped run;
* the alert rate (mode left CRUISE);
* the nuisance-alert rate: alerted although the unequipped flight never came within r_a
  horizontally *and* ``los_h_m`` vertically at one time;
* how many alerted encounters altitude removed (alerted planar, not alerted vertical).

With every vertical miss and rate 0, ``vertical`` equals ``planar`` exactly (tested).

    python -m uav_fuzzy_sim.evaluation.vertical --encounters 400 --controller fuzzy --out vertical.json
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uav_fuzzy_nav.guidance import CRUISE
from uav_fuzzy_nav.profile import Profile, load_profile
from uav_fuzzy_nav.resolution.registry import CONTROLLERS, make_controller

from ..sim.dynamics import UAVState
from ..sim.engines import COMPILED
from ..sim.loop import closed_loop_step, start_state
from ..sim.world import World
from . import encounters as enc

RUNS = ("unequipped", "planar", "vertical")


@dataclass(frozen=True)
class VerticalGeometry:
    """Each intruder's altitude at t = 0 and its vertical rate (E, N), the own-ship at z = 0."""

    z0_m: np.ndarray
    vz_m_s: np.ndarray

    def at(self, t_s: float) -> np.ndarray:
        return self.z0_m + self.vz_m_s * t_s


def draw_vertical(es: enc.EncounterSet, seed: int, h_cpa_max_m: float = 30.0, vz_max_m_s: float = 2.0,
                  level_fraction: float = 0.5) -> VerticalGeometry:
    """The vertical geometry of ``es``: a vertical miss at each intruder's horizontal CPA and a rate."""
    rng = np.random.default_rng(seed)
    shape = es.t_cpa_s.shape
    h_cpa = rng.uniform(-h_cpa_max_m, h_cpa_max_m, shape)
    vz = np.where(rng.random(shape) < level_fraction, 0.0, rng.uniform(-vz_max_m_s, vz_max_m_s, shape))
    return VerticalGeometry(h_cpa - vz * es.t_cpa_s, vz)


def fly(es: enc.EncounterSet, geometry: VerticalGeometry, controller: str, profile: Profile, vertical: bool,
        nmac_m: float, nmac_h_m: float, los_h_m: float) -> dict[str, np.ndarray]:
    """One open-air set flown by ``controller``; per-encounter truth from every step: whether a
    cylinder NMAC and a cylinder loss of separation happened, the least 3-D separation, alerted."""
    B, N = es.intruder_p0.shape[:2]
    ctrl = make_controller(controller, profile)
    state = start_state(UAVState.make(np.zeros(B), np.zeros(B), np.zeros(B), np.full(B, es.own_speed_m_s)),
                        es.route_end[None], N)
    world = World()
    dt = profile.vehicle.dt_s
    r_a = profile.guidance.r_a_m
    nmac, los = np.zeros(B, bool), np.zeros(B, bool)
    min_3d = np.full(B, np.inf)
    alerted = np.zeros(B, bool)
    for k in range(int(round(es.duration_s / dt))):
        t = k * dt
        p = es.intruder_p0 + es.intruder_v * t
        dz = geometry.at(t)  # the own-ship holds z = 0
        horiz = np.linalg.norm(p - state.uav.position[:, None, :], axis=-1)
        nmac |= ((horiz < nmac_m) & (np.abs(dz) < nmac_h_m)).any(axis=1)
        los |= ((horiz < r_a) & (np.abs(dz) < los_h_m)).any(axis=1)
        min_3d = np.minimum(min_3d, np.hypot(horiz, dz).min(axis=1))
        state, rec = closed_loop_step(state, world, ctrl, p, es.intruder_v, engine=COMPILED,
                                      vertical=(dz, geometry.vz_m_s) if vertical else None)
        alerted |= rec.command.mode != CRUISE
    return {"nmac": nmac, "los": los, "min_separation_3d_m": min_3d, "alerted": alerted}


def summarize(runs: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, float]]:
    """The figures of each run against the unequipped one (module docstring)."""
    ref = runs["unequipped"]
    no_conflict = ~ref["los"]
    out = {}
    for name, r in runs.items():
        row = {"p_nmac": float(r["nmac"].mean()), "p_los": float(r["los"].mean()),
               "alert_rate": float(r["alerted"].mean()),
               "nuisance_alert_rate": float(r["alerted"][no_conflict].mean()) if no_conflict.any() else float("nan"),
               "min_separation_3d_m": float(r["min_separation_3d_m"].min())}
        if name != "unequipped":
            row["risk_ratio"] = float(r["nmac"].mean() / ref["nmac"].mean()) if ref["nmac"].any() else float("nan")
            row["induced_los"] = int(np.sum(r["los"] & ~ref["los"]))
        out[name] = row
    if "planar" in runs and "vertical" in runs:
        out["altitude_removed_alerts"] = {
            "encounters": int(np.sum(runs["planar"]["alerted"] & ~runs["vertical"]["alerted"])),
            "added": int(np.sum(runs["vertical"]["alerted"] & ~runs["planar"]["alerted"]))}
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.evaluation.vertical", description=__doc__.splitlines()[0])
    p.add_argument("--encounters", type=int, default=400, help="open-air encounters (one intruder each)")
    p.add_argument("--seed", type=int, default=1, help="seed of the encounters and of their vertical geometry")
    p.add_argument("--profile", default="agile")
    p.add_argument("--controller", default="fuzzy", choices=sorted(CONTROLLERS))
    p.add_argument("--h-cpa-max-m", type=float, default=30.0, help="vertical miss at the CPA within +- this (m)")
    p.add_argument("--vz-max-m-s", type=float, default=2.0, help="vertical rates within +- this (m/s)")
    p.add_argument("--level-fraction", type=float, default=0.5, help="share of level intruders")
    p.add_argument("--nmac-m", type=float, default=0.5, help="NMAC cylinder radius (m; montecarlo's)")
    p.add_argument("--nmac-h-m", type=float, default=1.0, help="NMAC cylinder half-height (m)")
    p.add_argument("--los-h-m", type=float, default=3.0, help="loss of separation: vertical within this (m)")
    p.add_argument("--out", default="", help="write the figures as JSON here")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    bad = [n for n in ("encounters", "h_cpa_max_m", "vz_max_m_s", "nmac_m", "nmac_h_m", "los_h_m")
           if not getattr(args, n) > 0] + (["level_fraction"] if not 0 <= args.level_fraction <= 1 else [])
    if bad:
        print(f"vertical: --{bad[0].replace('_', '-')} is out of range", file=sys.stderr)
        return 2
    try:
        profile = load_profile(args.profile)
    except Exception as exc:  # noqa: BLE001 - a bad argument ends the command, naming it
        print(f"vertical: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    es = enc.generate(args.encounters, args.seed, profile)
    geo = draw_vertical(es, args.seed + 1, args.h_cpa_max_m, args.vz_max_m_s, args.level_fraction)
    runs = {name: fly(es, geo, "none" if name == "unequipped" else args.controller, profile, name == "vertical",
                      args.nmac_m, args.nmac_h_m, args.los_h_m) for name in RUNS}
    report = {"encounters": len(es), "seed": args.seed, "profile": args.profile, "controller": args.controller,
              "vertical_geometry": {"h_cpa_max_m": args.h_cpa_max_m, "vz_max_m_s": args.vz_max_m_s,
                                    "level_fraction": args.level_fraction},
              "cylinders": {"nmac_m": args.nmac_m, "nmac_h_m": args.nmac_h_m, "los_r_m": profile.guidance.r_a_m,
                            "los_h_m": args.los_h_m, "detector_h_m": profile.guidance.h_m_m},
              "results": summarize(runs), "wall_time_s": round(time.perf_counter() - t0, 1)}
    text = json.dumps(report, indent=2)
    if args.out:
        Path(args.out).write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
