"""ROS domain ids: which are safe, a clear refusal of the fatal ones, and leases of free ids.

Fast DDS derives its UDP ports from the domain id (RTPS port mapping, base 7400 + 250 per
domain). Above 232 the port overflows and Fast DDS ends the whole process with status 1 at the
first node ("Calculated port number is too high"), which under pytest or a supervisor is a
silent exit. ROS 2 advises 0-101 and 215-232 on Linux: the participant ports of the ids in
between fall in the kernel's ephemeral range (32768-60999), where another program's outgoing
connection can hold them.

``check`` turns an id the middleware would die on into a clear error, before any node starts.
``lease`` hands out a free id in the safe ranges to one holder (a test, a pytest worker, a
benchmark, a graph) by an exclusive ``flock`` on a per-id file, so concurrent holders on this
machine never share an id; the lock goes with its holder's process, even a killed one.
No rclpy here: the check runs before ``rclpy.init``.
"""
from __future__ import annotations

import errno
import fcntl
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

#: ids ROS 2 advises on Linux (inclusive ranges)
SAFE_RANGES: tuple[tuple[int, int], ...] = ((0, 101), (215, 232))
#: the largest id Fast DDS can map to ports at all
MAX_DOMAIN_ID = 232
#: never leased: the default domain of every ROS process, and the Makefile's demo/faults defaults
RESERVED: frozenset[int] = frozenset({0, 42, 43})
#: where the per-id lock files live (one directory per machine, shared by every user of it)
LOCK_DIR = Path(os.environ.get("UAV_FUZZY_DOMAIN_LOCKS", Path(tempfile.gettempdir()) / "uav_fuzzy_domain_locks"))


class DomainIdError(ValueError):
    """A ``ROS_DOMAIN_ID`` the middleware cannot use, or no free safe id left to lease."""


def is_safe(domain_id: int) -> bool:
    return any(lo <= domain_id <= hi for lo, hi in SAFE_RANGES)


def safe_ids() -> list[int]:
    """Every leasable id, in the order they are tried."""
    return [d for lo, hi in SAFE_RANGES for d in range(lo, hi + 1) if d not in RESERVED]


def check(value: str | int | None, source: str = "ROS_DOMAIN_ID") -> int | None:
    """The domain id ``value`` as an int (None when unset), or ``DomainIdError`` naming ``source``
    when it is not an integer in 0..232. An id outside the safe ranges but below 233 works and is
    returned; ``warning`` says why it is a poor choice."""
    if value is None or (isinstance(value, str) and value.strip() == ""):
        return None
    try:
        domain_id = int(value)
    except (TypeError, ValueError):
        raise DomainIdError(f"{source}={value!r} is not an integer domain id (0-{MAX_DOMAIN_ID})") from None
    if not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise DomainIdError(f"{source}={domain_id} is outside 0-{MAX_DOMAIN_ID}: Fast DDS cannot map it to "
                            "ports and ends the process at the first node; use 0-101 or 215-232")
    return domain_id


def warning(domain_id: int | None) -> str | None:
    """Why a workable id is still a poor one (its ports can collide with ephemeral ones), or None."""
    if domain_id is None or is_safe(domain_id):
        return None
    return (f"ROS_DOMAIN_ID={domain_id} is outside the ranges ROS 2 advises on Linux (0-101, 215-232): "
            "its ports can collide with the ephemeral port range")


def check_environment(env: dict[str, str] | None = None) -> int | None:
    """``check`` of ``$ROS_DOMAIN_ID`` (or of ``env``)."""
    return check((os.environ if env is None else env).get("ROS_DOMAIN_ID"))


@dataclass
class Lease:
    """One domain id held by this process until ``release`` (or until the process ends)."""

    domain_id: int
    _fd: int = field(repr=False, default=-1)

    def env(self) -> dict[str, str]:
        """The environment entries that put a process in this lease's domain, on localhost only."""
        return {"ROS_DOMAIN_ID": str(self.domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = -1

    def __enter__(self) -> "Lease":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def lease(lock_dir: Path | None = None) -> Lease:
    """The first id of ``safe_ids()`` that no other holder on this machine has, locked for this
    process; ``DomainIdError`` when every one is held."""
    lock_dir = Path(lock_dir or LOCK_DIR)
    lock_dir.mkdir(parents=True, exist_ok=True)
    for domain_id in safe_ids():
        fd = os.open(lock_dir / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                continue
            raise
        return Lease(domain_id, fd)
    raise DomainIdError(f"every safe ROS domain id is leased (locks in {lock_dir})")


def private_domain(env=os.environ) -> Lease | None:
    """Put ``env`` (the process environment by default) in a domain of its own on localhost: the
    ``ROS_DOMAIN_ID`` it already names if that one is usable (a caller such as a test has leased
    it), else a fresh lease, returned so that the caller keeps it for as long as it runs."""
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if check_environment(env) is not None:
        return None
    held = lease()
    env.update(held.env())
    return held
