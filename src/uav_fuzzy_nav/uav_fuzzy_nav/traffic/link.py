"""A MAVLink connection that collects ``ADSB_VEHICLE`` messages in a thread of its own
(pymavlink: its connection strings, ``udpin:0.0.0.0:14550``, ``tcp:host:5760``,
``/dev/ttyUSB0,57600``). The node drains it on its executor's thread, so the tracker is never
touched from two threads. Every message is timed on arrival with the caller's clock.
"""
from __future__ import annotations

import os
import queue
import threading
from typing import Callable


class AdsbLink:
    """Receives ADSB_VEHICLE messages from ``url`` until :meth:`close`."""

    def __init__(self, url: str, clock_s: Callable[[], float], source_system: int = 255, max_queue: int = 10_000):
        os.environ.setdefault("MAVLINK20", "1")  # MAVLink 2 from the first byte (signing needs it)
        from pymavlink import mavutil  # only a node that speaks MAVLink needs pymavlink

        self.url = url
        self.conn = mavutil.mavlink_connection(url, source_system=source_system, dialect="common")
        self.clock_s = clock_s
        self.received = 0
        self.overflowed = 0
        self.errors: list[str] = []
        self._queue: queue.Queue = queue.Queue(maxsize=max_queue)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"adsb:{url}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(type="ADSB_VEHICLE", blocking=True, timeout=0.2)
            except Exception as exc:  # noqa: BLE001 - a broken link is reported, the thread lives on
                self.errors.append(f"{type(exc).__name__}: {exc}")
                self._stop.wait(0.5)
                continue
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            self.received += 1
            try:
                self._queue.put_nowait((self.clock_s(), msg))
            except queue.Full:
                self.overflowed += 1

    def drain(self) -> list:
        """The (received_s, message) pairs that arrived since the last call."""
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.conn.close()
