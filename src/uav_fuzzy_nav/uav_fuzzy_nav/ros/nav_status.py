"""``nav_status`` (diagnostic_msgs/DiagnosticStatus), the controller's per-step report: the
facts of one command as key-value strings (docs/ros-interface.md lists the keys), in one
message reused from step to step."""
from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from .. import conflict as cf
from .. import mission as ms
from ..alerting import LEVEL_NAMES
from ..command_policy import Outcome
from .diagnostics import LEVELS


def step_values(out: Outcome, mission: ms.MissionState | None, ready: bool, sync_counts: dict,
                counters: dict[str, int], commands: dict[str, int], skipped_steps: int,
                odom_rejected: dict[str, int]) -> dict[str, str]:
    """The status of one command ``out`` (also ``/diagnostics``' values): mode, reason, the
    critical object and alert, the mission's progress, and every rejection counter."""
    return {
        "ready": str(int(ready)), "mode": out.mode, "command": out.kind, "reason": out.reason,
        "stale": ",".join(out.stale), "eta": f"{out.eta:.6f}", "critical": out.critical,
        "critical_track": str(out.track), "direction": cf.direction_name(out.direction),
        "alert": LEVEL_NAMES[out.alert[0]] if out.alert else "",
        "alert_track": str(out.alert[1]) if out.alert else "",
        "active_waypoint": str(int(mission.active[0])) if mission else "",
        "reached": ",".join(str(i) for i in np.flatnonzero(mission.status[0] == ms.REACHED)) if mission else "",
        "aborted": ",".join(str(i) for i in np.flatnonzero(mission.status[0] == ms.ABORTED)) if mission else "",
        "critical_x": repr(float(out.point[0])) if out.point else "",
        "critical_y": repr(float(out.point[1])) if out.point else "",
        "rejected_messages": str(counters["rejected_messages"]),
        "rejected_odom": str(sync_counts["trigger"][1]), "rejected_conflicts": str(sync_counts["conflicts"][1]),
        "rejected_scan": str(sync_counts["scan"][1]), "rejected_mission": str(counters["rejected_mission"]),
        "rejected_intruders": str(counters["rejected_intruders"]),
        "rows_dropped_conflicts": str(counters["rows_dropped_conflicts"]),
        "failsafe_steps": str(commands["degraded"] + commands["loiter"]),
        **{f"commands_{k}": str(v) for k, v in commands.items()},
        "skipped_steps": str(skipped_steps),
        **{f"odom_{k}": str(v) for k, v in odom_rejected.items()},
    }


class ReusedStatus:
    """One DiagnosticStatus for a stream whose keys do not change from message to message: its
    key-value objects are made once and only their values set (rclpy copies the message at each
    publish); a new key set makes a new message."""

    def __init__(self, name: str, hardware_id: str = "uav"):
        self.name, self.hardware_id = name, hardware_id
        self._msg: DiagnosticStatus | None = None

    def fill(self, level: str, message: str, values: dict[str, str]) -> DiagnosticStatus:
        msg = self._msg
        if msg is None or len(msg.values) != len(values) or any(kv.key != k for kv, k in zip(msg.values, values)):
            msg = self._msg = DiagnosticStatus(name=self.name, hardware_id=self.hardware_id,
                                               values=[KeyValue(key=k) for k in values])
        msg.level, msg.message = LEVELS[level], message
        for kv, v in zip(msg.values, values.values()):
            kv.value = v
        return msg
