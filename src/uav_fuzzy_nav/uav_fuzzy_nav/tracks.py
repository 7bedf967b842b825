"""Intruder tracks with identity per source (no rclpy).

A track is identified by its **source** (the index of the topic it came on, in the detector's
``intruder_topics``) and the **id** that source reported, so one source can never replace
another's intruder. Within one source, a report of a known id that the track cannot explain
(an older stamp, or a position farther from the track's constant-velocity prediction than
``gate_m``) is an id conflict: the report starts a second track with the same id instead of
moving the first (both are avoided until they time out), and the conflict is counted. A live
track is never evicted: beyond ``max_per_id`` tracks of one id further reports are dropped
(counted). Within one topic a publisher that reports an id *consistently* with its track's
motion cannot be told from its source: give each source its own topic. Each
track has a unique ``track`` number, which is what the controller latches its resolution on.

Stored as arrays over tracks and updated vectorized in the common case (every reported id of
the message unique, each known id with one track): a message of 1,000 intruders costs well
under a millisecond.
"""
from __future__ import annotations

import numpy as np

from .wire import INTRUDER_FIELDS, pad_intruder_rows

_W = len(INTRUDER_FIELDS)  # x y vx vy radius id z vz


class TrackTable:
    def __init__(self, timeout_s: float, gate_m: float = 2.0, max_per_id: int = 4):
        self.timeout_ns = int(timeout_s * 1e9)
        self.gate_m = gate_m
        self.max_per_id = max_per_id
        self.track = np.zeros(0, dtype=np.int64)
        self.source = np.zeros(0, dtype=np.int64)
        self.rows = np.zeros((0, _W))           # x y vx vy radius id z vz (wire.INTRUDER_FIELDS)
        self.stamp_ns = np.zeros(0, dtype=np.int64)
        self.heard_ns = np.zeros(0, dtype=np.int64)
        self._next = 0
        self.id_conflicts = 0
        self.dropped_reports = 0  # reports of an id that already has max_per_id tracks

    def __len__(self) -> int:
        return len(self.track)

    def _append(self, source: int, stamp_ns: int, heard_ns: int, rows: np.ndarray) -> None:
        n = len(rows)
        self.track = np.concatenate([self.track, np.arange(self._next, self._next + n, dtype=np.int64)])
        self._next += n
        self.source = np.concatenate([self.source, np.full(n, source, dtype=np.int64)])
        self.rows = np.concatenate([self.rows, rows])
        self.stamp_ns = np.concatenate([self.stamp_ns, np.full(n, stamp_ns, dtype=np.int64)])
        self.heard_ns = np.concatenate([self.heard_ns, np.full(n, heard_ns, dtype=np.int64)])

    def _errors(self, idx: np.ndarray, rows: np.ndarray, stamp_ns: int) -> np.ndarray:
        """Distance of each report from the prediction of track ``idx`` (inf for an older stamp)."""
        dt = (stamp_ns - self.stamp_ns[idx]) / 1e9
        pred = self.rows[idx, 0:2] + self.rows[idx, 2:4] * dt[:, None]
        err = np.hypot(*(pred - rows[:, 0:2]).T)
        return np.where(dt >= 0, err, np.inf)

    def update(self, source: int, stamp_ns: int, heard_ns: int, rows: np.ndarray) -> int:
        """Fold one message's valid rows in; returns the id conflicts it caused.

        Rows whose id is unique in the message and has at most one track of this source are
        handled vectorized; the others (a repeated id, an id with several tracks) one by one,
        after them. New tracks are numbered in that order (deterministic for a given input)."""
        rows = pad_intruder_rows(rows)
        if not len(rows):
            return 0
        ids = rows[:, 5]
        mine = np.flatnonzero(self.source == source)
        known_ids, counts = np.unique(self.rows[mine, 5], return_counts=True)
        _, first, in_msg = np.unique(ids, return_index=True, return_counts=True)
        unique_in_msg = np.zeros(len(ids), dtype=bool)
        unique_in_msg[first[in_msg == 1]] = True
        multi = np.isin(ids, known_ids[counts > 1])
        fast = unique_in_msg & ~multi
        # fast rows: match each to the one track of its id, if any
        single = mine[np.isin(self.rows[mine, 5], known_ids[counts == 1])]
        order = np.argsort(self.rows[single, 5])
        s_ids, s_idx = self.rows[single, 5][order], single[order]
        pos = np.clip(np.searchsorted(s_ids, ids), 0, max(len(s_ids) - 1, 0))
        has = fast & (s_ids[pos] == ids) if len(s_ids) else np.zeros(len(ids), dtype=bool)
        idx = s_idx[pos[has]] if len(s_ids) else np.zeros(0, dtype=np.int64)
        ok = self._errors(idx, rows[has], stamp_ns) <= self.gate_m
        upd = idx[ok]
        self.rows[upd], self.stamp_ns[upd], self.heard_ns[upd] = rows[has][ok], stamp_ns, heard_ns
        conflicts = int((~ok).sum())
        matched = np.zeros(len(ids), dtype=bool)
        matched[np.flatnonzero(has)[ok]] = True
        create = fast & ~matched       # unknown ids, and known ids the track cannot explain
        self._append(source, stamp_ns, heard_ns, rows[create])
        for i in np.flatnonzero(~fast):
            conflicts += self._update_one(source, stamp_ns, heard_ns, rows[i])
        self.id_conflicts += conflicts
        return conflicts

    def _update_one(self, source: int, stamp_ns: int, heard_ns: int, row: np.ndarray) -> int:
        hyps = np.flatnonzero((self.source == source) & (self.rows[:, 5] == row[5]))
        if len(hyps):
            err = self._errors(hyps, np.broadcast_to(row, (len(hyps), _W)), stamp_ns)
            best = int(np.argmin(err))
            if err[best] <= self.gate_m:
                i = hyps[best]
                self.rows[i], self.stamp_ns[i], self.heard_ns[i] = row, stamp_ns, heard_ns
                return 0
            if len(hyps) >= self.max_per_id:  # never evict a live track for a new report: drop the report
                self.dropped_reports += 1
                return 1
        self._append(source, stamp_ns, heard_ns, row[None])
        return int(len(hyps) > 0)

    def _keep(self, mask: np.ndarray) -> None:
        self.track, self.source, self.rows = self.track[mask], self.source[mask], self.rows[mask]
        self.stamp_ns, self.heard_ns = self.stamp_ns[mask], self.heard_ns[mask]

    def expire(self, now_ns: int) -> None:
        self._keep(now_ns - self.heard_ns <= self.timeout_ns)

    def current(self) -> tuple[np.ndarray, np.ndarray]:
        """Every live track in order of creation: (meta (M, 3) id, source, track; rows (M, 8), wire.INTRUDER_FIELDS)."""
        order = np.argsort(self.track, kind="stable")
        meta = np.column_stack([self.rows[order, 5], self.source[order], self.track[order]]).astype(float)
        return meta.reshape(-1, 3), self.rows[order]

    def stamps(self) -> np.ndarray:
        """The stamp (ns) of each live track's last report, in ``current``'s order."""
        return self.stamp_ns[np.argsort(self.track, kind="stable")]

    def clear(self) -> None:
        self._keep(np.zeros(len(self.track), dtype=bool))
