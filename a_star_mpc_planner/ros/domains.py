"""
ROS domains held while in use, so that two runs on one machine never share one.

A run (the demo, a test module) holds its ``ROS_DOMAIN_ID`` by an advisory lock on a file
of its own in :data:`LOCK_DIR`; the lock goes with the process, however it ends.
"""

import fcntl
import os
import tempfile
from typing import Iterable, Optional, TextIO, Tuple

LOCK_DIR = os.path.join(tempfile.gettempdir(), 'a_star_mpc_planner_ros_domains')


def claim_domain(candidates: Iterable[int]) -> Optional[Tuple[int, TextIO]]:
    """
    Return (domain, lock) for the first of ``candidates`` no other process holds.

    Close the lock to release the domain. None when every candidate is held.
    """
    os.makedirs(LOCK_DIR, exist_ok=True)
    for domain in candidates:
        lock = open(os.path.join(LOCK_DIR, f'{domain}.lock'), 'w')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        return domain, lock
    return None
