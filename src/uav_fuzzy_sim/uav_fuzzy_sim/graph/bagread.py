"""Reading a bag of the graph back (``read_bag``: every message in recorded order, with the run
info that ``bag.BagRecorder`` wrote) and checking its odometry against the sim's truth
(``check_against_truth``). Everything here takes the bag directory or its MCAP file."""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .messages import TF_TOPIC

RUN_INFO_KEY = "uav_fuzzy_nav.run_info"


class BagError(ValueError):
    """A bag that cannot be read (the message names the path and what is wrong)."""


def mcap_file(path: str | Path) -> Path:
    """The MCAP file of a bag given as its directory or as the file."""
    p = Path(path)
    if p.is_file():
        if p.suffix != ".mcap":
            raise BagError(f"{p}: not an MCAP file (expected a .mcap file or a bag directory)")
        return p
    if not p.exists() and p.suffix == ".mcap" and p.with_suffix("").is_dir():
        p = p.with_suffix("")  # --record NAME.mcap wrote the directory NAME
    if not p.exists():
        raise BagError(f"{p}: no such file or directory")
    meta = p / "metadata.yaml"
    if not meta.is_file():
        raise BagError(f"{p}: not a bag directory (no metadata.yaml)")
    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        files = [p / Path(f).name for f in info["relative_file_paths"]]
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{meta}: not rosbag2 metadata ({exc!r})") from None
    if info.get("storage_identifier") != "mcap" or len(files) != 1:
        raise BagError(f"{meta}: expected one MCAP file, got storage {info.get('storage_identifier')!r}, "
                       f"files {[f.name for f in files]}")
    if not files[0].is_file():
        raise BagError(f"{files[0]}: missing (named in {meta})")
    return files[0]


@dataclass
class BagMessage:
    topic: str
    type_name: str
    log_time_ns: int
    data: bytes


@dataclass
class BagContents:
    path: Path
    run_info: dict
    messages: list[BagMessage] = field(default_factory=list)  # in the order they were recorded

    def on(self, topic: str) -> list[BagMessage]:
        return [m for m in self.messages if m.topic == topic]


def read_bag(path: str | Path) -> BagContents:
    """Every message of a bag in recorded (file) order, with its run info (``{}`` if none)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    f = mcap_file(path)
    try:
        with open(f, "rb") as fh:
            reader = make_reader(fh)
            info = {}
            for meta in reader.iter_metadata():
                if meta.name == "rosbag2" and "serialized_metadata" in meta.metadata:
                    custom = (yaml.safe_load(meta.metadata["serialized_metadata"]) or {}).get("custom_data") or {}
                    if RUN_INFO_KEY in custom:
                        info = json.loads(custom[RUN_INFO_KEY])
            msgs = [BagMessage(ch.topic, schema.name if schema else "", m.log_time, bytes(m.data))
                    for schema, ch, m in reader.iter_messages(log_time_order=False)]
    except (McapError, OSError, ValueError, struct.error) as exc:
        raise BagError(f"{f}: not a readable MCAP file ({exc})") from None
    return BagContents(f, info, msgs)


def check_against_truth(contents: BagContents, truth, dt_s: float, odom_topic: str = "/odom",
                        run_steps: int | None = None) -> dict:
    """Odometry of the bag against the sim's truth (``truth.read_truth`` rows): every truth step
    of the run (the first ``run_steps``, default all) must have its odometry (stamp k x dt, same
    position to the bit); the steps the sim took after the run's end while the graph was being
    stopped may be missing at the end of the bag (counted as ``tail_missing``), never moved; the
    one state the sim sent after its last truth step (the answer it was waiting for when stopped)
    may be there too; repeats of a stamp (the sim's re-sent states) are counted, not missing steps."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    step_ns = {int(round(r.k * dt_s * 1e9)): r for r in truth}
    pending = int(round(len(truth) * dt_s * 1e9))
    seen: dict[int, tuple[float, float]] = {}
    messages = resent = 0
    for m in contents.on(odom_topic):
        messages += 1
        odom = deserialize_message(m.data, Odometry)
        ns = odom.header.stamp.sec * 1_000_000_000 + odom.header.stamp.nanosec
        if ns in seen:
            resent += 1
        seen[ns] = (odom.pose.pose.position.x, odom.pose.pose.position.y)
    absent = sorted(r.k for ns, r in step_ns.items() if ns not in seen)
    limit = len(truth) if run_steps is None else run_steps
    missing = [k for k in absent if k < limit]
    tail = [k for k in absent if k >= limit]
    if tail and max((r.k for r in truth if int(round(r.k * dt_s * 1e9)) in seen), default=-1) > tail[0]:
        missing += tail  # a gap in the tail with later steps recorded is a loss, not a ragged end
        tail = []
    moved = sorted(r.k for ns, r in step_ns.items() if ns in seen and seen[ns] != (r.x_m, r.y_m))
    extra = sorted(ns for ns in seen if ns not in step_ns and ns != pending)
    tf = len(contents.on(TF_TOPIC))
    return {"truth_steps": len(truth), "odom_messages": messages, "odom_steps": len(set(seen) & set(step_ns)),
            "resent": resent, "pending_state": pending in seen, "missing_steps": missing[:20],
            "n_missing": len(missing), "tail_missing": len(tail), "position_mismatch_steps": moved[:20],
            "unexpected_stamps_ns": extra[:20],
            "tf_messages": tf, "ok": not missing and not moved and not extra and tf == messages}
