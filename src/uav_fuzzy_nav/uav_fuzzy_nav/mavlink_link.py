"""One MAVLink connection owned by one thread (pymavlink): it receives every message into a
queue, timed on arrival with the caller's clock, and sends what the node queues, so that the
connection (its sequence numbers, its signing state) is never touched from two threads. The
node drains and fills the queues on its executor's thread.
"""
from __future__ import annotations

import os
import queue
import threading
from typing import Callable


#: where ``free_udp_port`` draws from: below Linux's default ephemeral range (32768-60999), so that
#: no socket the kernel numbers itself (every client socket, a udpout sender) can take the port
#: between the draw and the bind of the process it is meant for, and below DDS's (RTPS ports
#: start at 7400 + 250 x the domain id), so that no participant of any domain can either
FREE_PORT_RANGE = (4000, 7000)


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing holds now, drawn at random outside the ephemeral
    range. A port from ``bind(0)`` is an ephemeral one: on a busy machine another process's
    sender can be given it before our listener binds it (seen: ``Address already in use`` when a
    bridge started 2 s after the draw)."""
    import random
    import socket
    lo, hi = FREE_PORT_RANGE
    for _ in range(200):
        port = random.randint(lo, hi)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:
                continue
        return port
    raise OSError(f"no free UDP port in {lo}-{hi} after 200 draws")


class MavlinkLink:
    """Talks MAVLink on ``url`` (a pymavlink connection string) until :meth:`close`."""

    def __init__(self, url: str, clock_s: Callable[[], float], source_system: int, source_component: int = 0,
                 signing_key: bytes | None = None, allow_unsigned: bool = False, max_queue: int = 10_000,
                 types: tuple[str, ...] | None = None, poll_s: float = 0.005):
        """``types``: the message types kept (None: all); ``poll_s``: how long a receive waits,
        which bounds how late a queued message goes out (a link that sends nothing can wait long)."""
        os.environ.setdefault("MAVLINK20", "1")  # MAVLink 2 from the first byte (signing needs it)
        from pymavlink import mavutil  # only a node that speaks MAVLink needs pymavlink

        self.url = url
        self.conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                               dialect="common")
        self.conn.mav.robust_parsing = True  # a corrupt or refused message is BAD_DATA, not an exception
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True,
                                    allow_unsigned_callback=lambda mav, msg_id: allow_unsigned)
        self.clock_s = clock_s
        self.types = list(types) if types else None
        self.poll_s = poll_s
        self.received = 0
        self.bad_data = 0
        self.overflowed = 0
        self.errors: list[str] = []
        self._in: queue.Queue = queue.Queue(maxsize=max_queue)
        self._out: queue.Queue = queue.Queue(maxsize=max_queue)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"mavlink:{url}", daemon=True)
        self._thread.start()

    @property
    def mav(self):
        """The pymavlink encoder (``link.mav.heartbeat_encode(...)``): build messages with it, send
        them with :meth:`send`."""
        return self.conn.mav

    def signing_counts(self) -> dict[str, int]:
        s = self.conn.mav.signing
        return {"signed_good": s.goodsig_count, "signed_bad": s.badsig_count, "unsigned_accepted": s.unsigned_count,
                "rejected_signing": s.reject_count}

    def send(self, msg) -> None:
        try:
            self._out.put_nowait(msg)
        except queue.Full:
            self.overflowed += 1

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                while True:
                    try:
                        self.conn.mav.send(self._out.get_nowait())
                    except queue.Empty:
                        break
                msg = self.conn.recv_match(type=self.types, blocking=True, timeout=self.poll_s)
            except Exception as exc:  # noqa: BLE001 - a broken link is reported, the thread lives on
                self.errors.append(f"{type(exc).__name__}: {exc}")
                del self.errors[:-10]
                self._stop.wait(0.2)
                continue
            if msg is None:
                continue
            if msg.get_type() == "BAD_DATA":
                self.bad_data += 1
                continue
            self.received += 1
            try:
                self._in.put_nowait((self.clock_s(), msg))
            except queue.Full:
                self.overflowed += 1

    def drain(self) -> list:
        """The (received_s, message) pairs that arrived since the last call."""
        out = []
        while True:
            try:
                out.append(self._in.get_nowait())
            except queue.Empty:
                return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.conn.close()
