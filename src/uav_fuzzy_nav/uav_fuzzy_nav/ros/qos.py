"""Named QoS profiles of the topic contract (docs/ros-interface.md "Topics")."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Streams that the control loop consumes step by step (odom, scan, intruders, conflicts, cmd_vel).
STREAM = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: The same streams as our nodes publish them: keep last 1000 on the writer, so that a reliable
#: reader that falls behind for a while (a recorder on a busy machine: ``bringup --record``) is
#: sent what it missed instead of losing it; a reliable keep-last writer otherwise overwrites
#: what a slow reader has not acknowledged. Matching is unchanged (depth is not part of it).
STREAM_OUT = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


def stream_out(lockstep: bool) -> QoSProfile:
    """The detector's and controller's output streams: STREAM_OUT in lockstep (simulation: a
    recorder must get every step), STREAM in real time (a shallow history: on a lossy link a
    reliable writer never holds fresh commands behind a long backlog of old ones)."""
    return STREAM_OUT if lockstep else STREAM


#: The conflicts stream as the controller subscribes to it: reliable, keep last 50 (a flood of
#: garbage on the topic cannot displace the detector's messages).
STREAM_IN = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: Latched state that a late subscriber must get: mission, mode, world markers.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: /clock, as rosgraph expects it (reliable, volatile); as the sim publishes it, keep last 1000
#: for a recorder that falls behind (as STREAM_OUT).
CLOCK_OUT = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
CLOCK = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
#: Display-only markers.
DISPLAY = QoSProfile(depth=2, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
#: Recorders (bringup, bench probes): reliable with a deep reader queue, so that a recorder
#: that falls behind under load loses nothing (STREAM's depth 10 would drop the oldest).
RECORD = QoSProfile(depth=10000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: Sensor inputs we subscribe to (odom, scan, intruders): best effort, so that both reliable
#: and best-effort (sensor-data QoS) publishers are received; keep last 50, so that a flood of
#: garbage from another publisher cannot push the good messages out of the queue unread.
SENSOR_IN = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
#: /diagnostics, as diagnostic_updater publishes it.
DIAGNOSTICS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Recorders (the bag) on a latched topic: reliable, transient-local, so that the message sent
#: before the recorder subscribed comes too; keeps every later one.
RECORD_LATCHED = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Recorders on a topic with a best-effort publisher (a reliable reader would never match it).
RECORD_BEST_EFFORT = QoSProfile(depth=10000, history=HistoryPolicy.KEEP_LAST,
                                reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
#: The live view's subscriptions (uav_fuzzy_sim.liveview) to streams: best effort, so that both
#: reliable and best-effort publishers are received; keep last 100, so that a view briefly
#: behind loses nothing (what it does lose shows as a gap in the publisher's sequence numbers).
VIEW_IN = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)
#: The live view's subscriptions to latched topics: transient local (the last message of a
#: latched publisher reaches a view that subscribes late), reliable, keep last 100 (a burst of
#: mode changes is not collapsed to the newest).
VIEW_LATCHED_IN = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
