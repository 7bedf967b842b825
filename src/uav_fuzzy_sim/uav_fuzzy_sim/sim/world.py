"""Static obstacles (polygons, circles) and straight-flying intruders; ray casting and separation.

All geometry is vectorized: ray casting over (vehicles, beams, edges), separation over
(vehicles, obstacles). Coordinates are ENU metres in the ``map`` frame.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uav_fuzzy_nav.compiled import AVAILABLE

from .compiled import cast_batch
from .intruder_motion import Manoeuvre, track

_EPS = 1e-12


@dataclass(frozen=True)
class Polygon:
    """A closed polygon (vertices in order, either orientation)."""

    name: str
    vertices: np.ndarray  # (V, 2)

    @property
    def edges(self) -> np.ndarray:
        """(V, 2, 2): segment start and end."""
        return np.stack([self.vertices, np.roll(self.vertices, -1, axis=0)], axis=1)


@dataclass(frozen=True)
class Circle:
    name: str
    center: np.ndarray  # (2,)
    radius_m: float


@dataclass(frozen=True)
class Intruder:
    """A non-cooperative aircraft flying straight at constant speed (section 2.2), at an altitude
    that changes at a constant climb rate (our addition; 0 and 0: the paper's plane), or with
    one ``manoeuvre`` (a turn or a speed change for a time; ``intruder_motion``, our addition)."""

    name: str
    p0: np.ndarray  # (2,) position at t = 0, m
    velocity: np.ndarray  # (2,) m/s at t = 0 (throughout, without a manoeuvre)
    radius_m: float = 0.5  # collision radius (a collision is separation below it)
    z0_m: float = 0.0      # altitude at t = 0, m
    vz_m_s: float = 0.0    # climb rate, m/s
    manoeuvre: Manoeuvre | None = None

    def position(self, t_s: float | np.ndarray) -> np.ndarray:
        if self.manoeuvre is not None:
            return self._track(t_s)[0]
        return self.p0 + np.multiply.outer(np.asarray(t_s, dtype=float), self.velocity)

    def velocity_at(self, t_s: float) -> np.ndarray:
        return self._track(t_s)[1] if self.manoeuvre is not None else self.velocity

    def _track(self, t_s):
        m = self.manoeuvre
        return track(self.p0, self.velocity, t_s, m.start_s, m.duration_s, m.turn_rad_s, m.accel_m_s2)

    def altitude(self, t_s: float | np.ndarray) -> np.ndarray:
        return self.z0_m + np.asarray(t_s, dtype=float) * self.vz_m_s


@dataclass(frozen=True)
class World:
    """The static obstacle field and the intruders of one scenario."""

    polygons: tuple[Polygon, ...] = ()
    circles: tuple[Circle, ...] = ()
    intruders: tuple[Intruder, ...] = ()
    _edges: np.ndarray = field(init=False, repr=False, compare=False)
    _edge_owner: np.ndarray = field(init=False, repr=False, compare=False)
    kernel_arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        edges = [p.edges for p in self.polygons]
        owners = [np.full(len(p.vertices), i) for i, p in enumerate(self.polygons)]
        object.__setattr__(self, "_edges", np.concatenate(edges) if edges else np.zeros((0, 2, 2)))
        object.__setattr__(self, "_edge_owner", np.concatenate(owners) if owners else np.zeros(0, int))
        # The compiled kernels' view (uav_fuzzy_sim.compiled): edges, edge vectors, each polygon's
        # edge range and bounding circle (centre of its vertices, farthest vertex), circles.
        bound = np.zeros((len(self.polygons), 3))
        for i, p in enumerate(self.polygons):
            c = p.vertices.mean(axis=0)
            # the cast accepts hits up to 1e-9 of an edge's length past its ends: so does the circle
            longest = np.linalg.norm(p.edges[:, 1] - p.edges[:, 0], axis=1).max()
            bound[i] = (c[0], c[1], np.linalg.norm(p.vertices - c, axis=1).max() + 2e-9 * longest)
        offsets = np.concatenate([[0], np.cumsum([len(p.vertices) for p in self.polygons])]).astype(np.int64)
        circles = np.array([(c.center[0], c.center[1], c.radius_m) for c in self.circles]).reshape(-1, 3)
        e = np.ascontiguousarray(self._edges, dtype=float)
        object.__setattr__(self, "kernel_arrays", (e, np.ascontiguousarray(e[:, 1] - e[:, 0]), offsets, bound,
                                                   np.ascontiguousarray(circles, dtype=float)))

    @property
    def obstacle_names(self) -> list[str]:
        return [p.name for p in self.polygons] + [c.name for c in self.circles]

    def intruder_states(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities of all intruders at time t: (K, 2), (K, 2)."""
        if not self.intruders:
            return np.zeros((0, 2)), np.zeros((0, 2))
        pos = np.stack([i.position(t_s) for i in self.intruders])
        vel = np.stack([i.velocity_at(t_s) for i in self.intruders])
        return pos, vel

    def intruder_altitudes(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Altitudes and climb rates of all intruders at time t: (K,), (K,)."""
        return (np.array([float(i.altitude(t_s)) for i in self.intruders]),
                np.array([i.vz_m_s for i in self.intruders], dtype=float))

    def cast(self, origin: np.ndarray, angles_rad: np.ndarray, range_max_m: float,
             quantize: bool = False) -> np.ndarray:
        """Range of each ray to the nearest static obstacle; inf where nothing within range
        (compiled; ``cast_reference`` is the numpy original, equal to it bit for bit).

        Parameters
        ----------
        origin : ndarray (B, 2)
        angles_rad : ndarray (B, K)
            World-frame ray directions.
        quantize : bool
            Round the ranges to float32 (as a ``sensor_msgs/LaserScan`` carries them).
        """
        if not AVAILABLE:  # pragma: no cover
            out = self.cast_reference(origin, angles_rad, range_max_m)
            return out.astype(np.float32).astype(np.float64) if quantize else out
        origin = np.ascontiguousarray(np.atleast_2d(np.asarray(origin, dtype=float)))
        angles = np.ascontiguousarray(np.broadcast_to(np.asarray(angles_rad, dtype=float),
                                                      (len(origin), np.shape(angles_rad)[-1])))
        out = np.empty(angles.shape)
        cast_batch(origin, angles, *self.kernel_arrays, float(range_max_m), bool(quantize), out)
        return out

    def cast_reference(self, origin: np.ndarray, angles_rad: np.ndarray, range_max_m: float) -> np.ndarray:
        """``cast`` in numpy over (vehicles, beams, edges): the readable reference."""
        origin = np.atleast_2d(np.asarray(origin, dtype=float))
        d = np.stack([np.cos(angles_rad), np.sin(angles_rad)], axis=-1)  # (B, K, 2)
        best = np.full(angles_rad.shape, np.inf)
        if len(self._edges):
            p = self._edges[:, 0]  # (E, 2)
            e = self._edges[:, 1] - p
            op = p[None, :, :] - origin[:, None, :]  # (B, E, 2)
            denom = d[:, :, None, 0] * e[None, None, :, 1] - d[:, :, None, 1] * e[None, None, :, 0]
            t_num = op[:, None, :, 0] * e[None, None, :, 1] - op[:, None, :, 1] * e[None, None, :, 0]
            u_num = op[:, None, :, 0] * d[:, :, None, 1] - op[:, None, :, 1] * d[:, :, None, 0]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = t_num / denom
                u = u_num / denom
            # a small tolerance on u so that a ray through a vertex cannot slip between its edges
            ok = (np.abs(denom) > _EPS) & (t >= 0.0) & (u >= -1e-9) & (u <= 1.0 + 1e-9)
            best = np.minimum(best, np.where(ok, t, np.inf).min(axis=-1))
        for c in self.circles:
            oc = origin[:, None, :] - c.center  # (B, 1, 2)
            b = (d * oc).sum(-1)
            cc = (oc * oc).sum(-1) - c.radius_m ** 2
            disc = b * b - cc
            root = np.sqrt(np.maximum(disc, 0.0))
            t = np.where(cc <= 0.0, 0.0, -b - root)
            ok = (disc >= 0.0) & (t >= 0.0)
            best = np.minimum(best, np.where(ok, t, np.inf))
        return np.where(best <= range_max_m, best, np.inf)

    def static_separation(self, points: np.ndarray) -> np.ndarray:
        """Signed distance from each point (B, 2) to each obstacle's boundary, (B, O).

        Negative inside an obstacle. Polygons first, then circles (``obstacle_names`` order).
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        cols = []
        if self.polygons:
            p = self._edges[:, 0]
            e = self._edges[:, 1] - p
            w = points[:, None, :] - p[None]  # (B, E, 2)
            s = np.clip((w * e).sum(-1) / np.maximum((e * e).sum(-1), _EPS), 0.0, 1.0)
            dist = np.linalg.norm(w - s[..., None] * e, axis=-1)  # (B, E)
            # crossing-number inside test, per edge, summed per polygon
            y0, y1 = self._edges[:, 0, 1], self._edges[:, 1, 1]
            x0, x1 = self._edges[:, 0, 0], self._edges[:, 1, 0]
            py, px = points[:, None, 1], points[:, None, 0]
            straddle = (y0 > py) != (y1 > py)
            with np.errstate(divide="ignore", invalid="ignore"):
                xint = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
            crosses = straddle & (px < xint)
            for i in range(len(self.polygons)):
                mask = self._edge_owner == i
                d_i = dist[:, mask].min(axis=1)
                inside = crosses[:, mask].sum(axis=1) % 2 == 1
                cols.append(np.where(inside, -d_i, d_i))
        for c in self.circles:
            cols.append(np.linalg.norm(points - c.center, axis=-1) - c.radius_m)
        return np.stack(cols, axis=1) if cols else np.zeros((len(points), 0))
