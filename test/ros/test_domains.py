"""A ROS domain held by one run on this machine is never chosen by another."""

import subprocess
import sys

from a_star_mpc_planner.ros.demo import choose_domain, DEMO_DOMAINS
from a_star_mpc_planner.ros.domains import claim_domain

# Above the 1-101 that the tests and the demo use, so that no concurrent run holds them.
FREE = [200 + k for k in range(20)]
HOLDS_AND_ASKS = '''
import sys
from a_star_mpc_planner.ros.domains import claim_domain
print(claim_domain([int(a) for a in sys.argv[1:]])[0])
'''


def test_a_domain_held_by_one_process_is_skipped_by_another():
    first = claim_domain(FREE)
    assert first is not None
    held, lock = first
    try:
        rest = [d for d in FREE if d != held]
        out = subprocess.run([sys.executable, '-c', HOLDS_AND_ASKS, str(held), str(rest[0])],
                             capture_output=True, text=True, check=True).stdout
        assert int(out) == rest[0]
    finally:
        lock.close()
    out = subprocess.run([sys.executable, '-c', HOLDS_AND_ASKS, str(held)],
                         capture_output=True, text=True, check=True).stdout
    assert int(out) == held                       # released with the lock


def test_the_demo_takes_a_requested_domain_as_it_is_and_else_a_free_one():
    assert choose_domain(5, '5') == (5, None)
    domain, lock = choose_domain(None, '7')
    try:
        assert domain in DEMO_DOMAINS and domain != 7 and lock is not None
        assert claim_domain([domain]) is None     # held while the demo runs
    finally:
        lock.close()
