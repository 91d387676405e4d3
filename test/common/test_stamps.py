"""Freshness from header stamps, with the guard against stamps in the future or far past."""

from a_star_mpc_planner.common.stamps import measured_time


def test_a_delayed_message_is_as_old_as_its_stamp():
    assert measured_time(10.0, 0.3, 1.0) == (10.0 - 0.3, '')


def test_an_unstamped_message_is_as_old_as_its_arrival():
    assert measured_time(10.0, None, 1.0) == (10.0, '')


def test_a_stamp_in_the_future_or_far_past_falls_back_to_the_arrival_and_says_so():
    when, why = measured_time(10.0, -2.0, 1.0)
    assert when == 10.0 and 'in the future' in why
    when, why = measured_time(10.0, 3600.0, 1.0)
    assert when == 10.0 and 'before it arrived' in why
    assert measured_time(10.0, -0.01, 1.0) == (10.0, '')       # within the tolerance
