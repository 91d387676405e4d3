"""The progress checker (Nav2's, on a counted clock) and the NO_PROGRESS stall detector."""

from a_star_mpc_planner.control.progress import (path_change, ProgressChecker, ProgressConfig,
                                                 reachable_goal, StallDetector)
import numpy as np

CFG = ProgressConfig(required_movement_radius=0.5, movement_time_allowance=2.0,
                     progress_path_change=0.3)
STRAIGHT = np.column_stack([np.linspace(0.0, 4.0, 41), np.zeros(41)])


def test_progress_checker_fails_only_after_the_allowance_without_moving():
    checker = ProgressChecker(0.5, 2.0)
    assert checker.check(0.0, (0.0, 0.0))              # the first call is the baseline
    assert checker.check(1.0, (0.2, 0.0)) and checker.elapsed_s == 1.0
    assert checker.check(2.0, (0.3, 0.0))              # 2.0 s: not over the allowance
    assert not checker.check(2.5, (0.3, 0.0))          # 2.5 s within 0.5 m: no progress


def test_moving_the_radius_makes_a_new_baseline():
    checker = ProgressChecker(0.5, 2.0)
    checker.check(0.0, (0.0, 0.0))
    checker.check(1.9, (0.5, 0.0))                     # moved 0.5 m: the clock restarts
    assert checker.elapsed_s == 0.0
    assert checker.check(3.5, (0.6, 0.0)) and checker.elapsed_s == 1.6


def test_paused_time_does_not_count():
    checker = ProgressChecker(0.5, 2.0)
    checker.check(0.0, (0.0, 0.0))
    checker.check(1.0, (0.0, 0.0))
    checker.pause()                                    # e.g. an e-stop for 100 s
    assert checker.check(101.0, (0.0, 0.0)) and checker.elapsed_s == 1.0
    checker.reset()
    assert checker.elapsed_s == 0.0


def test_reachable_goal_is_the_path_end_only_within_the_max_shift():
    goal = (4.3, 0.0)
    target, shift = reachable_goal(goal, STRAIGHT, tolerance=0.1, max_shift=0.5)
    assert np.allclose(target, (4.0, 0.0)) and abs(shift - 0.3) < 1e-9
    target, _ = reachable_goal(goal, STRAIGHT, tolerance=0.1, max_shift=0.2)
    assert np.allclose(target, goal)
    target, shift = reachable_goal(goal, None, tolerance=0.1, max_shift=0.5)
    assert np.allclose(target, goal) and shift == 0.0


def test_path_change_is_the_symmetric_hausdorff_distance():
    assert path_change(STRAIGHT, STRAIGHT + [0.0, 0.25]) == 0.25
    assert path_change(None, STRAIGHT) == float('inf')


def _stall(stall, path, blocking):
    """Drive ``stall`` to NO_PROGRESS: counted cycles at one spot past the allowance."""
    stall.configure(CFG)
    for k in range(4):
        stalled = stall.observe(1.0 * k, (1.0, 0.0), True, path, blocking)
    return stalled


def test_stall_detector_stalls_and_names_the_obstacle_ahead():
    stall = StallDetector()
    blocking, _ = stall.update(STRAIGHT, (1.0, 0.0), np.array([[1.5, 0.05]]), CFG, 0.3)
    assert len(blocking) == 1
    assert _stall(stall, STRAIGHT, blocking) and stall.stalled
    assert 'no progress' in stall.reason and '1 obstacle point(s)' in stall.reason
    # still blocked, same path: holds
    _, released = stall.update(STRAIGHT, (1.0, 0.0), np.array([[1.5, 0.05]]), CFG, 0.3)
    assert released == '' and stall.stalled
    # the obstacle leaves the path ahead: released
    _, released = stall.update(STRAIGHT, (1.0, 0.0), None, CFG, 0.3)
    assert 'obstacle on the path ahead is gone' in released and not stall.stalled


def test_stall_detector_is_released_by_a_different_path_only():
    stall = StallDetector()
    assert _stall(stall, STRAIGHT, None)
    _, released = stall.update(STRAIGHT + [0.0, 0.1], (1.0, 0.0), None, CFG, 0.3)
    assert released == '' and stall.stalled          # 0.1 m < progress_path_change
    _, released = stall.update(STRAIGHT + [0.0, 0.5], (1.0, 0.0), None, CFG, 0.3)
    assert 'a new path' in released and not stall.stalled


def test_uncounted_cycles_never_stall():
    stall = StallDetector()
    stall.configure(CFG)
    assert not any(stall.observe(float(k), (1.0, 0.0), False, STRAIGHT, None)
                   for k in range(10))
    assert not stall.stalled
