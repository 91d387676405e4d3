"""
When stamped data was measured, on the clock it arrived by, with a guard against bad stamps.

A message's header stamp says when its data was measured (on the ROS clock); its age at
arrival is the ROS clock's now minus that stamp. Data delayed in a driver or on a link is
then as old as it is, not as fresh as its arrival. A stamp in the future, or older than
its arrival by more than a bound (a sensor on another clock, an unset or skewed stamp),
is not believed: the arrival time is used, and the reason is reported.
"""

from typing import Optional, Tuple

FUTURE_TOLERANCE_S = 0.05     # a stamp this far ahead of the receiver's clock is still taken


def measured_time(arrival: float, age_s: Optional[float], max_delay_s: float,
                  future_tolerance_s: float = FUTURE_TOLERANCE_S) -> Tuple[float, str]:
    """
    Return when data that arrived at ``arrival`` was measured, and why a stamp was not used.

    ``age_s``: the stamp's age at arrival (None: unstamped, the arrival time is used and
    nothing is reported). Returns ``(arrival - age, '')`` for a believable stamp, else
    ``(arrival, reason)``.
    """
    if age_s is None:
        return arrival, ''
    if age_s < -future_tolerance_s:
        return arrival, f'stamped {-age_s:.2f} s in the future: its arrival time is used'
    if age_s > max_delay_s:
        return arrival, (f'stamped {age_s:.2f} s before it arrived (> stamp_max_delay_s '
                         f'{max_delay_s:.2f} s: another clock?): its arrival time is used')
    return arrival - max(age_s, 0.0), ''
