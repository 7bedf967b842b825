"""The bands stream: one vehicle's ``bands.Bands`` -> rows of ``wire.BANDS_FIELDS`` (heading
candidates first, in grid order from -pi, then speed candidates from v_min)."""
from __future__ import annotations

import numpy as np

from .bands import HEADING, SPEED, Bands
from .wire import BANDS_FIELDS

F = {name: i for i, name in enumerate(BANDS_FIELDS)}


def bands_table(b: Bands, row: int, psi: float, speed_m_s: float) -> np.ndarray:
    """Rows (H + S, len(BANDS_FIELDS)) of vehicle ``row``; ``psi`` its present heading (the one a
    speed band holds), ``speed_m_s`` the speed a heading band flies (the present one, clipped to
    the limits as the manoeuvre does)."""
    H, S = len(b.headings_rad), len(b.speeds_m_s)
    rows = np.zeros((H + S, len(BANDS_FIELDS)))
    head, spd = slice(0, H), slice(H, H + S)
    rows[head, F["kind"]], rows[spd, F["kind"]] = HEADING, SPEED
    rows[head, F["heading"]], rows[spd, F["heading"]] = b.headings_rad, psi
    rows[head, F["speed"]], rows[spd, F["speed"]] = speed_m_s, b.speeds_m_s
    rows[head, F["conflict"]], rows[spd, F["conflict"]] = b.heading_conflict[row], b.speed_conflict[row]
    rows[head, F["time_to_los"]] = b.heading_time_to_los_s[row]
    rows[spd, F["time_to_los"]] = b.speed_time_to_los_s[row]
    rows[head, F["min_separation"]] = b.heading_min_separation_m[row]
    rows[spd, F["min_separation"]] = b.speed_min_separation_m[row]
    rows[head, F["x"]], rows[head, F["y"]] = b.heading_end_m[row, :, 0], b.heading_end_m[row, :, 1]
    rows[spd, F["x"]], rows[spd, F["y"]] = b.speed_end_m[row, :, 0], b.speed_end_m[row, :, 1]
    return rows
