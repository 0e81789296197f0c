# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""A ``ROS_DOMAIN_ID`` of one's own: domains leased through lock files on this machine.

Every test and script runs its nodes in a domain of its own (loopback discovery), so two
runs on one machine never hear each other -- but only if no two concurrent runs pick the same
number.  A random pick does not guarantee that (a test suite walks through dozens of
domains), so a run *leases* its domain: an exclusive ``flock`` on
``$MIRRORBOT_DOMAIN_LOCKS/<id>.lock`` (default ``/tmp/mirrorbot-domains``), held while the
run uses the domain and released by the kernel when the holder exits, even by SIGKILL.
``scripts/_env.sh`` takes the same locks with ``flock(1)``.  No rclpy here.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

#: Domains handed out (0 is ROS' default, left to the user; ids above 101 collide with
#: Linux's ephemeral ports, docs/multihost.md).
LOW, HIGH = 1, 100


def lock_dir():
    path = Path(os.environ.get("MIRRORBOT_DOMAIN_LOCKS", "/tmp/mirrorbot-domains"))
    path.mkdir(parents=True, exist_ok=True)
    return path


class Lease:
    """A held domain: ``.domain``; :meth:`release` (or the process's exit) frees it."""

    def __init__(self, domain, fd):
        self.domain, self._fd = int(domain), fd

    def release(self):
        if self._fd is not None:
            os.close(self._fd)      # closing the descriptor drops the flock
            self._fd = None


def lease(start=None, low=LOW, high=HIGH):
    """Lease the first free domain at or after ``start`` (cycling through ``low..high``).

    Raises RuntimeError naming the lock folder when every domain is taken.
    """
    n = high - low + 1
    first = (int(start) - low) % n if start is not None else os.getpid() % n
    folder = lock_dir()
    for i in range(n):
        domain = low + (first + i) % n
        fd = os.open(folder / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return Lease(domain, fd)
    raise RuntimeError(f"every ROS domain {low}..{high} is leased (locks in {folder}); "
                       "stop other MirrorBot runs or set ROS_DOMAIN_ID yourself")
