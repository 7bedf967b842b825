"""Studies behind figures quoted in docs/ (not benchmarks; each prints what the docs quote).

  python bench/studies.py sensitivity [--boundaries 7 7.5 8 8.5 9] [--scenarios ...]
      min separation per scenario against the safety boundary (docs/results.md "Sensitivity")
  python bench/studies.py parity [--scenarios ...]
      lockstep ROS graph against the in-process runner: max position deviation (docs/ros-interface.md "Parity")
  python bench/studies.py surface [--grids 101x271 201x541 401x1081]
      bilinear compiled control surface against the exact engine (docs/performance.md "Performance")
  python bench/studies.py profile [--scenario s1_straight] [--steps 400]
      cProfile of the in-process closed loop, per step (docs/performance.md "Performance")
  python bench/studies.py sign-condition
      where theta_e * omega_c <= 0 (eq. 19-20) fails on the OAFLC grid (docs/algorithm.md "Stability claim")
"""
from __future__ import annotations

import argparse
import cProfile
import csv
import math
import os
import pstats
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from uav_fuzzy_nav.fuzzy import FuzzySystem
from uav_fuzzy_nav.guidance import CascadeController, eq20_error_angle
from uav_fuzzy_nav.profile import with_guidance
from uav_fuzzy_nav.ros import domain
from uav_fuzzy_sim.sim.dynamics import UAVState
from uav_fuzzy_sim.sim.loop import closed_loop_step, start_state
from uav_fuzzy_sim.evaluation.run import run_scenario
from uav_fuzzy_sim.sim.scenario import load_scenario, scenario_names


def sensitivity(args) -> None:
    names = args.scenarios or scenario_names()
    print("safety_boundary_m  " + "  ".join(f"{n[:2]:>6}" for n in names) + "   (min separation m; X = collided)")
    for boundary in args.boundaries:
        cells = []
        for n in names:
            sc = load_scenario(n)
            sc = replace(sc, profile=with_guidance(sc.profile, safety_boundary_m=boundary))
            m, _ = run_scenario(sc)
            cells.append(f"{m['min_separation_m']:5.2f}{'X' if m['collided'] else ' '}")
        print(f"{boundary:17.1f}  " + "  ".join(cells))


def _xy(path: Path) -> np.ndarray:
    with open(path) as f:
        return np.array([[float(r["x_m"]), float(r["y_m"])] for r in csv.DictReader(f)])


def parity(args) -> None:
    names = args.scenarios or scenario_names()
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ)
        held = domain.private_domain(env)  # noqa: F841  (held while the graphs run)
        for n in names:
            for module, out in (("uav_fuzzy_sim.bringup", "graph"), ("uav_fuzzy_sim.run", "inproc")):
                extra = ["--no-plot"] if out == "inproc" else []
                subprocess.run([sys.executable, "-m", module, "--scenario", n, "--out", f"{tmp}/{out}", *extra],
                               check=True, capture_output=True, env=env)
            g, i = _xy(Path(tmp, "graph", n, "trajectory.csv")), _xy(Path(tmp, "inproc", n, "trajectory.csv"))
            dev = float(np.hypot(*(g - i).T).max()) if len(g) == len(i) else math.inf
            print(f"{n:24} steps graph {len(g)} in-process {len(i)}  max deviation {dev:.3g} m")


def surface(args) -> None:
    for name in ("oaflc", "ptflc"):
        fis = FuzzySystem.load(name)
        a, b = fis.definition.inputs
        rng = np.random.default_rng(0)
        x = {a.name: rng.uniform(*a.universe, 4000), b.name: rng.uniform(*b.universe, 4000)}
        truth = fis(**x)
        for spec in args.grids:
            na, nb = (int(v) for v in spec.split("x"))
            ga, gb = np.linspace(*a.universe, na), np.linspace(*b.universe, nb)
            t0 = time.perf_counter()
            grid = fis(**dict(zip((a.name, b.name), np.meshgrid(ga, gb, indexing="ij"))))
            build = time.perf_counter() - t0
            ia = np.clip(np.searchsorted(ga, x[a.name]) - 1, 0, na - 2)
            ib = np.clip(np.searchsorted(gb, x[b.name]) - 1, 0, nb - 2)
            fa, fb = (x[a.name] - ga[ia]) / (ga[1] - ga[0]), (x[b.name] - gb[ib]) / (gb[1] - gb[0])
            errs = []
            for o in fis.definition.outputs:
                s = grid[o.name]
                v = (s[ia, ib] * (1 - fa) * (1 - fb) + s[ia + 1, ib] * fa * (1 - fb)
                     + s[ia, ib + 1] * (1 - fa) * fb + s[ia + 1, ib + 1] * fa * fb)
                errs.append(f"{o.name} {np.abs(v - truth[o.name]).max() / o.span:.2e}")
            print(f"{name} grid {spec:>9}: build {build:5.1f} s, max error / range: {', '.join(errs)}")


def profile(args) -> None:
    sc = load_scenario(args.scenario)
    ctrl = CascadeController.from_config(sc.profile)
    s = sc.start
    state = start_state(UAVState.make(s.x_m, s.y_m, np.radians(s.psi_deg), s.v_m_s), sc.waypoints,
                        len(sc.world.intruders))
    for _ in range(5):
        state, _ = closed_loop_step(state, sc.world, ctrl)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(args.steps):
        state, _ = closed_loop_step(state, sc.world, ctrl)
    prof.disable()
    rows = sorted(((ct, f.split("/")[-1], fn) for (f, _, fn), (_, _, _, ct, _) in pstats.Stats(prof).stats.items()),
                  reverse=True)
    for ct, f, fn in rows[:args.top]:
        print(f"{ct / args.steps * 1e6:8.0f} us/step (cumulative)  {f}:{fn}")


def sign_condition(args) -> None:
    fis = FuzzySystem.load("oaflc")
    d, th = np.meshgrid(np.linspace(0.0, 10.0, 201), np.linspace(-135.0, 135.0, 541))
    bad = eq20_error_angle(th) * fis(d_o=d, theta_o1=th)["omega"] > 1e-9
    print(f"fails on {bad.mean():.1%} of the 201 x 541 grid; |theta_o1| in [{np.abs(th[bad]).min():.1f}, "
          f"{np.abs(th[bad]).max():.1f}] deg, d_o in [{d[bad].min():.2f}, {d[bad].max():.2f}] m")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="study", required=True)
    p = sub.add_parser("sensitivity")
    p.add_argument("--boundaries", type=float, nargs="+", default=[7.0, 7.5, 8.0, 8.5, 9.0])
    p.add_argument("--scenarios", nargs="*")
    p = sub.add_parser("parity")
    p.add_argument("--scenarios", nargs="*")
    p = sub.add_parser("surface")
    p.add_argument("--grids", nargs="+", default=["101x271", "201x541", "401x1081"])
    p = sub.add_parser("profile")
    p.add_argument("--scenario", default="s1_straight")
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--top", type=int, default=12)
    sub.add_parser("sign-condition")
    args = parser.parse_args(argv)
    {"sensitivity": sensitivity, "parity": parity, "surface": surface, "profile": profile,
     "sign-condition": sign_condition}[args.study](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
