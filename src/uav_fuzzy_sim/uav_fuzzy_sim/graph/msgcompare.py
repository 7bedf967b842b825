"""What makes two serialized messages the same output (the replay's comparison): their decoded
values, every field, floats bit for bit and NaN equal to NaN, a point cloud by its fields' values
per point, a status by its key/values. Not the CDR bytes: the serializer leaves alignment
padding uninitialised, so one message serialized twice can differ in its padding."""
from __future__ import annotations

import math

from .messages import msg_class


def flatten(msg, prefix: str = "") -> dict[str, object]:
    """A message as {dotted.field: value} (sequences of messages indexed)."""
    out: dict[str, object] = {}
    fields = getattr(msg, "get_fields_and_field_types", None)
    if fields is None:
        return {prefix: msg}
    for name in fields():
        v = getattr(msg, name)
        key = f"{prefix}.{name}" if prefix else name
        if hasattr(v, "get_fields_and_field_types"):
            out.update(flatten(v, key))
        elif isinstance(v, (list, tuple)) and v and hasattr(v[0], "get_fields_and_field_types"):
            for i, item in enumerate(v):
                out.update(flatten(item, f"{key}[{i}]"))
        else:
            out[key] = v.tolist() if hasattr(v, "tolist") else (bytes(v) if isinstance(v, (bytes, bytearray)) else v)
    return out


def cloud_rows(msg) -> dict[str, list[float]]:
    """Every point's value of every field (as floats); the raw bytes if the layout does not fit."""
    import numpy as np
    kinds = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
    data = bytes(msg.data)
    n = msg.width * msg.height
    order = ">" if msg.is_bigendian else "<"
    try:
        dt = np.dtype({"names": [f.name for f in msg.fields],
                       "formats": [order + kinds[f.datatype] for f in msg.fields],
                       "offsets": [f.offset for f in msg.fields], "itemsize": msg.point_step})
        arr = np.frombuffer(data, dt, n) if n else np.zeros(0, dt)
    except (KeyError, ValueError, TypeError):
        return {"@data": list(data)}
    return {name: [float(x) for x in arr[name]] for name in dt.names}


def fields_of(type_name: str, raw: bytes) -> dict[str, object]:
    """A message's decoded values by field name (a status's key/values by key, a cloud's points
    by field: what is compared)."""
    from rclpy.serialization import deserialize_message
    m = deserialize_message(raw, msg_class(type_name))
    if type_name == "diagnostic_msgs/msg/DiagnosticStatus":
        return {"level": m.level, "name": m.name, "message": m.message, "hardware_id": m.hardware_id,
                **{f"values[{kv.key}]": kv.value for kv in m.values}, "@keys": tuple(kv.key for kv in m.values)}
    if type_name == "sensor_msgs/msg/PointCloud2":
        return {**{k: v for k, v in flatten(m).items() if k != "data"},
                **{f"point[{i}].{name}": x for name, col in cloud_rows(m).items() for i, x in enumerate(col)}}
    return flatten(m)


def _canon(v):
    if isinstance(v, float):
        return "nan" if math.isnan(v) else v.hex()
    if isinstance(v, (list, tuple)):
        return tuple(_canon(x) for x in v)
    return v


def canonical(type_name: str, raw: bytes) -> tuple:
    """Equal for messages of equal values (floats bit for bit), whatever their padding bytes."""
    return tuple((k, _canon(v)) for k, v in fields_of(type_name, raw).items())


def describe(type_name: str, recorded: bytes, replayed: bytes, limit: int = 3) -> str:
    """The first fields in which two messages differ."""
    fa, fb = fields_of(type_name, recorded), fields_of(type_name, replayed)
    diffs = []
    for k in list(fa) + [k for k in fb if k not in fa]:
        va, vb = fa.get(k, "<absent>"), fb.get(k, "<absent>")
        if _canon(va) != _canon(vb):
            diffs.append(f"{k}: recorded {va!r}, replayed {vb!r}")
    if not diffs:
        return "same values"
    more = f" (+{len(diffs) - limit} more)" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more
