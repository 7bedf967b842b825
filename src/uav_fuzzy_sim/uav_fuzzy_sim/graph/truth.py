"""The simulator's ground truth, one line per step (no rclpy).

The sim is the one source of truth: for every step it writes the true state, the command it
applied (and how old that command was), the true separation to every obstacle and intruder,
and whether the UAV collided, flushed line by line. Evaluation (bringup's ``metrics.json``,
the fault campaign) is built from this file, never from what the nodes under test reported,
so a step with no command or no status still counts and a collision cannot be missed.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sim.scenario import Scenario
from ..sim.separation import centre_separation, centre_separation_3d, collided

BASE = ("k", "t_s", "x_m", "y_m", "psi_rad", "v_m_s", "omega_rad_s", "cmd_v_m_s", "cmd_omega_rad_s",
        "cmd_age_steps", "cmd_source", "min_separation_m", "collided", "z_m", "vz_m_s", "cmd_vz_m_s")


@dataclass(frozen=True)
class TruthRow:
    k: int
    t_s: float
    x_m: float
    y_m: float
    psi_rad: float
    v_m_s: float
    omega_rad_s: float
    cmd_v_m_s: float
    cmd_omega_rad_s: float
    cmd_age_steps: int      # steps since the applied command arrived (0: it answered this step's state)
    cmd_source: str         # controller, vehicle_failsafe (no command for cmd_timeout_s), initial
    min_separation_m: float
    collided: bool
    separation_m: dict[str, float]
    z_m: float = 0.0         # altitude (the vertical channel; 0 in a file without it)
    vz_m_s: float = 0.0
    cmd_vz_m_s: float = 0.0


def object_names(scenario: Scenario, others: tuple[str, ...] = ()) -> list[str]:
    """Obstacles, intruders, then ``others`` (the other vehicles of a multi-UAV scenario)."""
    w = scenario.world
    return list(w.obstacle_names) + [i.name for i in w.intruders] + list(others)


def true_separation(scenario: Scenario, t_s: float, x: float, y: float, others_xy: np.ndarray | None = None,
                    others_radius: np.ndarray | None = None, z: float = 0.0,
                    others_z: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
    """Separation to every object (``object_names`` order) and whether the UAV collided:
    inside an obstacle, or closer to an intruder's (another vehicle's) centre than its radius.
    Centre distances are 3-D (``separation.centre_separation_3d``): the obstacles are prisms of
    every height, the intruders and other vehicles at their altitudes (the UAV at ``z``)."""
    w = scenario.world
    xy = np.array([[x, y]])
    static = w.static_separation(xy)[0] if (w.polygons or w.circles) else np.zeros(0)
    if w.intruders:
        d_i = np.array([float(np.hypot(*(i.position(t_s) - xy[0]))) for i in w.intruders])
        d_i = centre_separation_3d(d_i, w.intruder_altitudes(t_s)[0] - z)
        radius = np.array([i.radius_m for i in w.intruders])
    else:
        d_i, radius = np.zeros(0), np.zeros(0)
    if others_xy is not None and len(others_xy):
        d_o = centre_separation(xy[0], np.asarray(others_xy))
        if others_z is not None:
            d_o = centre_separation_3d(d_o, np.asarray(others_z, dtype=float) - z)
        d_i = np.concatenate([d_i, d_o])
        radius = np.concatenate([radius, np.asarray(others_radius, dtype=float)])
    return np.concatenate([static, d_i]), bool(collided(static, d_i, radius))


class TruthLog:
    """Writes the truth of each step to a CSV file as it happens (flushed per line); ``others``:
    the names of the other vehicles, whose positions each ``write`` is given."""

    def __init__(self, path: str | Path, scenario: Scenario, others: tuple[str, ...] = ()):
        self.scenario = scenario
        self.names = object_names(scenario, others)
        self._f = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115 - closed in close()
        self._w = csv.writer(self._f)
        self._w.writerow(list(BASE) + [f"sep:{n}" for n in self.names])
        self._f.flush()

    def write(self, k: int, t_s: float, state: tuple[float, float, float, float, float], cmd: tuple[float, float],
              cmd_age_steps: int, cmd_source: str, others_xy: np.ndarray | None = None,
              others_radius: np.ndarray | None = None, vertical: tuple[float, float, float] = (0.0, 0.0, 0.0),
              others_z: np.ndarray | None = None) -> bool:
        """Log step ``k``; returns whether the UAV has collided at it. ``vertical``: (z, vz, the
        climb-rate command applied)."""
        x, y, psi, v, omega = state
        z, vz, cmd_vz = vertical
        sep, collided = true_separation(self.scenario, t_s, x, y, others_xy, others_radius, z, others_z)
        min_sep = float(sep.min()) if len(sep) else float("inf")
        self._w.writerow([k, repr(t_s), repr(x), repr(y), repr(psi), repr(v), repr(omega), repr(cmd[0]), repr(cmd[1]),
                          cmd_age_steps, cmd_source, repr(min_sep), int(collided), repr(float(z)), repr(float(vz)),
                          repr(float(cmd_vz))] + [repr(float(s)) for s in sep])
        self._f.flush()
        return collided

    def close(self) -> None:
        self._f.close()


def parse_row(rec: dict[str, str]) -> TruthRow:
    return TruthRow(int(rec["k"]), float(rec["t_s"]), float(rec["x_m"]), float(rec["y_m"]), float(rec["psi_rad"]),
                    float(rec["v_m_s"]), float(rec["omega_rad_s"]), float(rec["cmd_v_m_s"]),
                    float(rec["cmd_omega_rad_s"]), int(rec["cmd_age_steps"]), rec["cmd_source"],
                    float(rec["min_separation_m"]), rec["collided"] == "1",
                    {k[4:]: float(v) for k, v in rec.items() if k.startswith("sep:")},
                    *(float(rec.get(k) or 0.0) for k in ("z_m", "vz_m_s", "cmd_vz_m_s")))


def truth_path_of(path: str | Path, vehicle: str) -> Path:
    """The truth file of one vehicle: ``path`` itself for the unnamed single UAV, else
    ``<stem>_<vehicle><suffix>`` beside it (truth.csv -> truth_uav1.csv)."""
    path = Path(path)
    return path if not vehicle else path.with_name(f"{path.stem}_{vehicle}{path.suffix or '.csv'}")


def read_truth(path: str | Path) -> list[TruthRow]:
    """Every complete line of a truth file; raises ValueError if a step is missing."""
    with open(path, encoding="utf-8", newline="") as f:
        text = f.read()
    if not text.endswith("\n"):  # a line being written
        text = text[: text.rfind("\n") + 1]
    rows = [parse_row(r) for r in csv.DictReader(text.splitlines())]
    for i, r in enumerate(rows):
        if r.k != i:
            raise ValueError(f"{path}: truth step {i} is missing (found step {r.k})")
    return rows


class TruthTail:
    """Follows a truth file being written: ``poll()`` returns the rows added since the last call
    (a file written anew starts over)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._pos = 0
        self._header: list[str] | None = None
        self.rows: list[TruthRow] = []
        self.restarts = 0

    def poll(self) -> list[TruthRow]:
        if not self.path.exists():
            return []
        if self.path.stat().st_size < self._pos:  # written anew (a respawned sim restarts the scenario)
            self._pos, self._header, self.rows = 0, None, []
            self.restarts += 1
        with open(self.path, "rb") as f:
            f.seek(self._pos)
            chunk = f.read()
        end = chunk.rfind(b"\n")
        if end < 0:
            return []
        self._pos += end + 1
        lines = chunk[: end + 1].decode("utf-8").splitlines()
        if self._header is None:
            self._header, lines = next(csv.reader([lines[0]])), lines[1:]
        new = [parse_row(dict(zip(self._header, r))) for r in csv.reader(lines)]
        self.rows.extend(new)
        return new
