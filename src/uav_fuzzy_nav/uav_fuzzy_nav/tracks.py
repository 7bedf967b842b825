"""Intruder tracks with identity per source (no rclpy).

A track is identified by its **source** (the index of the topic it came on, in the detector's
``intruder_topics``) and the **id** that source reported, so one source can never replace
another's intruder. Within one source, a report of a known id that the track cannot explain
(an older stamp, or a position farther from the track's constant-velocity prediction than
``gate_m``) is an id conflict: the report starts a second track with the same id instead of
moving the first (both are avoided until they time out), and the conflict is counted. Each
track has a unique ``track`` number, which is what the controller latches its resolution on.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Track:
    track: int
    source: int
    row: np.ndarray      # x y vx vy radius id
    stamp_ns: int        # stamp of the report
    heard_ns: int        # receiver's clock when it arrived


class TrackTable:
    def __init__(self, timeout_s: float, gate_m: float = 2.0, max_per_id: int = 4):
        self.timeout_ns = int(timeout_s * 1e9)
        self.gate_m = gate_m
        self.max_per_id = max_per_id
        self._tracks: dict[tuple[int, int], list[Track]] = {}
        self._next = 0
        self.id_conflicts = 0

    def update(self, source: int, stamp_ns: int, heard_ns: int, rows: np.ndarray) -> int:
        """Fold one message's valid rows in; returns the id conflicts it caused."""
        conflicts = 0
        for row in np.asarray(rows, dtype=float).reshape(-1, 6):
            key = (source, int(row[5]))
            hyps = self._tracks.setdefault(key, [])
            best = None
            for h in hyps:
                dt = (stamp_ns - h.stamp_ns) / 1e9
                if dt < 0:
                    continue
                err = float(np.hypot(*(h.row[0:2] + h.row[2:4] * dt - row[0:2])))
                if err <= self.gate_m and (best is None or err < best[0]):
                    best = (err, h)
            if best is not None:
                best[1].row, best[1].stamp_ns, best[1].heard_ns = row.copy(), stamp_ns, heard_ns
                continue
            if hyps:
                conflicts += 1
            if len(hyps) >= self.max_per_id:
                hyps.remove(min(hyps, key=lambda h: h.heard_ns))
            hyps.append(Track(self._next, source, row.copy(), stamp_ns, heard_ns))
            self._next += 1
        self.id_conflicts += conflicts
        return conflicts

    def expire(self, now_ns: int) -> None:
        for key in list(self._tracks):
            self._tracks[key] = [h for h in self._tracks[key] if now_ns - h.heard_ns <= self.timeout_ns]
            if not self._tracks[key]:
                del self._tracks[key]

    def current(self) -> list[Track]:
        """Every live track, in order of creation."""
        return sorted((h for hyps in self._tracks.values() for h in hyps), key=lambda h: h.track)

    def clear(self) -> None:
        self._tracks.clear()
