"""The wire contract of the point-cloud streams, ``intruders``, ``conflicts`` and ``bands``: one layout
and one set of row bounds, used by every encoder and every decoder (no rclpy; the message
classes are wrapped in ``ros/convert.py``).

* A cloud whose layout does not match the contract (a needed field missing, of another
  datatype or count, overlapping another, outside ``point_step``; ``row_step``, ``height x
  row_step`` or the data length inconsistent; big-endian) is rejected whole: its bytes cannot
  be read as what they claim to be.
* Otherwise each row is checked against :data:`INTRUDER_BOUNDS` / :data:`CONFLICT_BOUNDS`;
  a bad row is dropped and counted, never the whole message. The detector checks what it
  publishes with the same bounds, so nothing it sends can be refused by the controller.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

FLOAT32 = 7  #: sensor_msgs/PointField.FLOAT32
FLOAT64 = 8  #: sensor_msgs/PointField.FLOAT64
#: what a viewer draws (RViz2, Foxglove): float32 x, y, z first (z: the altitude where a stream
#: has one, else 0)
VIEW_FIELDS = ("x", "y", "z")
#: the full-precision twin of a viewer coordinate (what our nodes read when it is there)
PRECISE = {"x": "x_f64", "y": "y_f64", "z": "z_f64"}
_VIEW_STEP = 16  # x, y, z float32 and 4 bytes of padding: the float64 fields stay 8-byte aligned
_SIZES = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 8: 8}  # PointField datatype -> bytes
_DTYPES = {1: "i1", 2: "u1", 3: "<i2", 4: "<u2", 5: "<i4", 6: "<u4", 7: "<f4", 8: "<f8"}
#: float32 holds every integer up to 2^24 exactly; an integer field beyond it was rounded
_F32_EXACT = 2.0 ** 24

#: x, y, z (m, the odometry's frame; z up, the same datum as the odometry's z), vx, vy, vz (m/s),
#: radius (m), id. z NaN (or no z field at all) says the altitude is unknown: the detector then
#: treats the intruder as co-altitude (the conservative reading) and says so; vz missing is 0.
#: z and vz come last, so that the offsets of the earlier fields are those of the planar contract.
INTRUDER_FIELDS = ("x", "y", "vx", "vy", "radius", "id", "z", "vz")
#: kind: 0 static obstacle (nearest point of a scan run), 1 intruder. id: the intruder's id as
#: its source reported it (static: beam index). source: index of the intruder topic in the
#: detector's ``intruder_topics``. track: the detector's own track number, unique per track
#: (one id reported inconsistently gives two tracks). critical: 1 for the static point the
#: cascade serves. x, y: the object's point in map. bearing is relative to the heading (rad).
#: direction: -1 cw, +1 acw, 0 none (static rows: the shorter way around). heading: resolution
#: heading (rad, map; eq. 11-13). intercept_*: eq. 4-6 (bearing relative to the heading,
#: distance s_u in m, inf if none). alert: the intruder's alert level with hysteresis (0 none,
#: 1 preventive, 2 corrective, 3 warning; alerting.py), 0 on static rows; last, so that the
#: offsets of the earlier fields are those of the contract before it. dz, dvz: the intruder's
#: altitude minus the own-ship's (m) and its rate (m/s), 0 for an unknown altitude (co-altitude)
#: and on static rows; the vertical half of ``conflict`` (``conflict.vertical_conflict``).
CONFLICT_FIELDS = ("kind", "id", "source", "track", "critical", "x", "y", "vx", "vy", "range", "bearing", "d_c",
                   "d_p", "tau", "conflict", "direction", "heading", "intercept_bearing", "intercept_distance",
                   "alert", "dz", "dvz")
#: fields a decoder accepts missing (a producer of the contract before them, or a foreign one),
#: read as this value: every encoder of ours writes them
OPTIONAL_FIELDS = {"alert": 0.0, "dz": 0.0, "dvz": 0.0, "z": float("nan"), "vz": 0.0}

#: sanity bounds: a value beyond them is a corrupted message, not a state to fly on
MAX_POSITION_M = 1.0e7
MAX_SPEED_M_S = 1.0e3
MAX_TURN_RATE_RAD_S = 1.0e2
MAX_ID = 2**31 - 1
MAX_RADIUS_M = 1.0e3
_ANGLE = 4 * np.pi


@dataclass(frozen=True)
class Bound:
    lo: float
    hi: float
    integer: bool = False
    may_be_inf: bool = False  # +inf allowed (no closest approach ahead, no intercept point)
    may_be_nan: bool = False  # NaN allowed: "unknown" (an intruder's altitude)


INTRUDER_BOUNDS = {
    "x": Bound(-MAX_POSITION_M, MAX_POSITION_M), "y": Bound(-MAX_POSITION_M, MAX_POSITION_M),
    "vx": Bound(-MAX_SPEED_M_S, MAX_SPEED_M_S), "vy": Bound(-MAX_SPEED_M_S, MAX_SPEED_M_S),
    "radius": Bound(0.0, MAX_RADIUS_M), "id": Bound(0, MAX_ID, integer=True),
    "z": Bound(-MAX_POSITION_M, MAX_POSITION_M, may_be_nan=True), "vz": Bound(-MAX_SPEED_M_S, MAX_SPEED_M_S),
}
CONFLICT_BOUNDS = {
    "kind": Bound(0, 1, integer=True), "id": Bound(0, MAX_ID, integer=True),
    "source": Bound(0, 1024, integer=True), "track": Bound(0, 2**53, integer=True),
    "critical": Bound(0, 1, integer=True),
    "x": Bound(-MAX_POSITION_M, MAX_POSITION_M), "y": Bound(-MAX_POSITION_M, MAX_POSITION_M),
    "vx": Bound(-MAX_SPEED_M_S, MAX_SPEED_M_S), "vy": Bound(-MAX_SPEED_M_S, MAX_SPEED_M_S),
    "range": Bound(0.0, 4 * MAX_POSITION_M), "bearing": Bound(-_ANGLE, _ANGLE),
    "d_c": Bound(0.0, 4 * MAX_POSITION_M), "d_p": Bound(-4 * MAX_POSITION_M, 4 * MAX_POSITION_M, may_be_inf=True),
    "tau": Bound(-1e12, 1e12, may_be_inf=True), "conflict": Bound(0, 1, integer=True),
    "direction": Bound(-1, 1, integer=True), "heading": Bound(-_ANGLE, _ANGLE),
    "intercept_bearing": Bound(-_ANGLE, _ANGLE),
    "intercept_distance": Bound(0.0, 4 * MAX_POSITION_M, may_be_inf=True),
    "alert": Bound(0, 3, integer=True),
    "dz": Bound(-4 * MAX_POSITION_M, 4 * MAX_POSITION_M), "dvz": Bound(-2 * MAX_SPEED_M_S, 2 * MAX_SPEED_M_S),
}
assert tuple(INTRUDER_BOUNDS) == INTRUDER_FIELDS and tuple(CONFLICT_BOUNDS) == CONFLICT_FIELDS

#: the ``bands`` stream (uav_fuzzy_nav.bands), one row per candidate manoeuvre: kind 0 heading
#: band, 1 speed band; x, y: where the manoeuvre puts the UAV at the end of the look-ahead (m,
#: the odometry's frame: the fan a viewer draws); heading (rad, world frame, ENU) and speed
#: (m/s) the manoeuvre flies (a heading row: its candidate heading at the present speed; a speed
#: row: its candidate speed on the present heading); conflict 1/0; time_to_los: the first loss
#: of separation (s; +inf if none within the look-ahead); min_separation: the least distance to
#: an intruder in view within the look-ahead (m; +inf with none in view)
BANDS_FIELDS = ("kind", "x", "y", "heading", "speed", "conflict", "time_to_los", "min_separation")
BANDS_BOUNDS = {
    "kind": Bound(0, 1, integer=True),
    "x": Bound(-MAX_POSITION_M, MAX_POSITION_M), "y": Bound(-MAX_POSITION_M, MAX_POSITION_M),
    "heading": Bound(-_ANGLE, _ANGLE), "speed": Bound(0.0, MAX_SPEED_M_S), "conflict": Bound(0, 1, integer=True),
    "time_to_los": Bound(0.0, 1e12, may_be_inf=True),
    "min_separation": Bound(0.0, 4 * MAX_POSITION_M, may_be_inf=True),
}
assert tuple(BANDS_BOUNDS) == BANDS_FIELDS
#: the ``traffic`` stream (uav_fuzzy_nav.traffic_node's geodetic input, for a stack that already
#: decodes ADS-B / Remote ID), one row per report: address (the aircraft's ICAO or other
#: address, an integer); lat_deg, lon_deg (WGS84); alt_m above mean sea level; course_deg over
#: ground, clockwise from true north; ground_speed_m_s; vertical_rate_m_s, positive up; tslc_s,
#: the age of the information (time since last contact). NaN says "unknown" (a receiver's
#: validity flag unset); rows are checked by the traffic core, not by bounds here.
TRAFFIC_FIELDS = ("address", "lat_deg", "lon_deg", "alt_m", "course_deg", "ground_speed_m_s", "vertical_rate_m_s",
                  "tslc_s")
#: fields that hold integers (ids, flags): a foreign cloud may send them as any PointField integer type
INTEGER_FIELDS = frozenset(n for b in (INTRUDER_BOUNDS, CONFLICT_BOUNDS, BANDS_BOUNDS) for n, x in b.items()
                           if x.integer) | {"address"}


class WireError(ValueError):
    """A cloud whose layout does not match the contract (rejected whole)."""


@dataclass(frozen=True)
class Layout:
    """What a PointCloud2 says about its bytes (the message fields, without the message class)."""

    fields: tuple[tuple[str, int, int, int], ...]  # (name, offset, datatype, count)
    point_step: int
    row_step: int
    width: int
    height: int
    is_bigendian: bool
    data_len: int


@functools.lru_cache(maxsize=None)  # one entry per contract (the names are module constants)
def _plan(names: tuple[str, ...]) -> tuple[np.dtype, tuple[tuple[str, int, int, int], ...], tuple[int, ...]]:
    """The record dtype and the fields of the contract layout of ``names``, and the columns of
    the float32 view (x, y, z, those present), computed once per contract."""
    view = "x" in names and "y" in names
    head = list(VIEW_FIELDS) if view else []
    start = _VIEW_STEP if view else 0
    dtype = np.dtype({"names": [*head, *(PRECISE.get(m, m) for m in names)],
                      "formats": ["<f4"] * len(head) + ["<f8"] * len(names),
                      "offsets": [0, 4, 8][:len(head)] + [start + 8 * i for i in range(len(names))],
                      "itemsize": start + 8 * len(names)})
    fields = tuple((f, o, FLOAT32, 1) for f, o in zip(head, (0, 4, 8))) + tuple(
        (PRECISE.get(m, m), start + 8 * i, FLOAT64, 1) for i, m in enumerate(names))
    view_cols = tuple(names.index(c) for c in VIEW_FIELDS if c in names) if view else ()
    return dtype, fields, view_cols


def encode(rows: np.ndarray, names: tuple[str, ...]) -> tuple[tuple[tuple[str, int, int, int], ...], int, bytes]:
    """(fields, point_step, data) of the contract layout: ``x, y, z`` float32 for viewers, then
    every named field as float64 in ``names`` order (``x``/``y``/``z`` as ``x_f64``/...). A stream
    with no position (``TRAFFIC_FIELDS``: geodetic rows) is float64 fields alone."""
    dtype, fields, view_cols = _plan(names)
    rows = np.ascontiguousarray(rows, dtype="<f8").reshape(-1, len(names))
    step = dtype.itemsize
    out = np.zeros((len(rows), step), dtype=np.uint8)
    start = step - 8 * len(names)
    out[:, start:] = rows.view(np.uint8).reshape(len(rows), 8 * len(names))  # the float64 fields, in order
    if view_cols:
        with np.errstate(over="ignore", invalid="ignore"):  # the view may round; the float64 twins do not
            out[:, :4 * len(view_cols)] = np.ascontiguousarray(rows[:, view_cols], dtype="<f4").view(np.uint8)
    return fields, step, out.tobytes()


def check_layout(layout: Layout, names: tuple[str, ...]) -> dict[str, tuple[int, str]]:
    """(offset, numpy dtype) of each of ``names`` if the layout matches the contract; raises
    WireError naming what does not. A field may be FLOAT32 or FLOAT64 (a foreign stack's usual
    float32 ``x, y, z`` cloud is read), an integer field (``INTEGER_FIELDS``: ids, flags) any
    integer type as well; ``x``/``y`` are read from ``x_f64``/``y_f64`` when present. A missing
    field of ``OPTIONAL_FIELDS`` is left out of the result (``decode`` fills in its value)."""
    if layout.is_bigendian:
        raise WireError("big-endian clouds are not supported")
    if layout.point_step <= 0 or layout.width < 0 or layout.height < 0:
        raise WireError(f"point_step {layout.point_step}, width {layout.width}, height {layout.height} are not valid")
    if layout.row_step != layout.point_step * layout.width:
        raise WireError(f"row_step {layout.row_step} is not width x point_step = {layout.point_step * layout.width}")
    if layout.data_len != layout.row_step * layout.height:
        raise WireError(f"data has {layout.data_len} bytes, expected height x row_step = "
                        f"{layout.row_step * layout.height}")
    return _field_offsets(layout.fields, layout.point_step, names)


@functools.lru_cache(maxsize=64)  # a stream keeps its layout: checked once, not per message (bounded:
def _field_offsets(fields: tuple[tuple[str, int, int, int], ...], point_step: int,  # a foreign one may vary)
                   names: tuple[str, ...]) -> dict[str, tuple[int, str]]:
    """The fields part of ``check_layout`` (WireError naming what does not match)."""
    by_name: dict[str, tuple[int, int, int]] = {}
    extents = []
    for name, offset, datatype, count in fields:
        if name in by_name:
            raise WireError(f"field {name!r} appears twice")
        size = _SIZES.get(datatype)
        if size is None or count < 1:
            raise WireError(f"field {name!r} has datatype {datatype} and count {count}")
        if offset < 0 or offset + size * count > point_step:
            raise WireError(f"field {name!r} lies outside point_step {point_step}")
        by_name[name] = (offset, datatype, count)
        extents.append((offset, offset + size * count, name))
    extents.sort()
    for (a0, a1, an), (b0, b1, bn) in zip(extents, extents[1:]):
        if b0 < a1:
            raise WireError(f"fields {an!r} and {bn!r} overlap")
    offsets = {}
    for name in names:
        field = PRECISE.get(name) if PRECISE.get(name) in by_name else name
        if field not in by_name:
            if name in OPTIONAL_FIELDS:
                continue
            raise WireError(f"field {name!r} is missing")
        offset, datatype, count = by_name[field]
        allowed = _DTYPES if name in INTEGER_FIELDS else (FLOAT32, FLOAT64)
        if datatype not in allowed or count != 1:
            kinds = "a FLOAT64, FLOAT32 or integer type" if name in INTEGER_FIELDS else "FLOAT64 (datatype 8) or FLOAT32 (7)"
            raise WireError(f"field {field!r} must be one {kinds}, got datatype {datatype} count {count}")
        offsets[name] = (offset, _DTYPES[datatype])
    return offsets


def decode(layout: Layout, data: bytes, names: tuple[str, ...]) -> np.ndarray:
    """(N, len(names)) float64 rows of a cloud whose layout matches (else WireError)."""
    offsets = check_layout(layout, names)
    n = layout.width * layout.height
    out = np.empty((n, len(names)))
    if not n:
        return out
    for j, name in enumerate(names):
        if name not in offsets:  # an optional field the cloud does not carry
            out[:, j] = OPTIONAL_FIELDS[name]
            continue
        o, dtype = offsets[name]
        # the column in place: a strided view of the buffer (no copy), then converted to float64
        out[:, j] = np.ndarray((n,), dtype=dtype, buffer=data, offset=o, strides=(layout.point_step,))
        if dtype == "<f4" and name in INTEGER_FIELDS:  # beyond 2^24 the integer was rounded: drop the row
            out[np.abs(out[:, j]) > _F32_EXACT, j] = np.nan
    return out


_BOUND_ARRAYS: dict[int, tuple[np.ndarray, ...]] = {}


def _bound_arrays(bounds: dict[str, Bound]) -> tuple[np.ndarray, ...]:
    """The bounds as column vectors (lo, hi, may_be_inf, integer), built once per bounds table."""
    key = id(bounds)
    if key not in _BOUND_ARRAYS:
        b = list(bounds.values())
        _BOUND_ARRAYS[key] = (np.array([x.lo for x in b], dtype=float), np.array([x.hi for x in b], dtype=float),
                              np.array([x.may_be_inf for x in b]), np.array([x.integer for x in b]),
                              np.array([x.may_be_nan for x in b]))
    return _BOUND_ARRAYS[key]


def row_ok(rows: np.ndarray, bounds: dict[str, Bound]) -> np.ndarray:
    """(N,) bool: the rows that satisfy every bound (NaN never does)."""
    rows = np.asarray(rows, dtype=float).reshape(-1, len(bounds))
    lo, hi, may_be_inf, integer, may_be_nan = _bound_arrays(bounds)
    with np.errstate(invalid="ignore"):
        inside = (rows >= lo) & (rows <= hi)
        inside |= may_be_inf & (rows == np.inf)
        inside |= may_be_nan & np.isnan(rows)
        inside &= ~integer | (np.floor(rows) == rows)
    ok = inside.all(axis=1)
    if bounds is INTRUDER_BOUNDS and len(rows):
        ok &= np.hypot(rows[:, 2], rows[:, 3]) <= MAX_SPEED_M_S
    return ok


def valid_rows(rows: np.ndarray, bounds: dict[str, Bound]) -> tuple[np.ndarray, int]:
    """The rows within bounds, and how many were dropped."""
    rows = np.asarray(rows, dtype=float).reshape(-1, len(bounds))
    ok = row_ok(rows, bounds)
    return rows[ok], int((~ok).sum())


def pad_intruder_rows(rows: np.ndarray) -> np.ndarray:
    """(N, 8) intruder rows from rows of the planar layout (N, 6: x y vx vy radius id; z unknown,
    NaN, and vz 0, as a decoder reads a cloud without them) or of the full one."""
    rows = np.asarray(rows, dtype=float)
    rows = rows.reshape(-1, rows.shape[-1] if rows.ndim > 1 else (len(rows) or len(INTRUDER_FIELDS)))
    if rows.shape[1] == len(INTRUDER_FIELDS):
        return rows
    if rows.shape[1] != 6:
        raise ValueError(f"intruder rows have {rows.shape[1]} columns, expected 6 or {len(INTRUDER_FIELDS)}")
    pad = np.column_stack([np.full(len(rows), np.nan), np.zeros(len(rows))])
    return np.concatenate([rows, pad], axis=1)
