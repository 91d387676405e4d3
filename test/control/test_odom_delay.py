"""Odometry delay compensation: the lag-model prediction against the closed form."""

import math

from a_star_mpc_planner.control.odom_delay import DelayCompensator, DelayConfig
from a_star_mpc_planner.control.mpc.lag_model import lag_rollout
import numpy as np
import pytest

TAU = 0.15


def straight_line(t, v):
    """Return the closed form from rest under a step command v: position, speed at t."""
    decay = math.exp(-t / TAU)
    return v * (t - TAU * (1.0 - decay)), v * (1.0 - decay)


def test_rollout_matches_the_closed_form_on_a_straight_line():
    x = lag_rollout([0.0] * 6, [0.0], [[0.4, 0.0, 0.0]], 0.0, 0.35, TAU, 0.1,
                    max_step_s=0.0005)
    position, speed = straight_line(0.35, 0.4)
    assert x[0] == pytest.approx(position, abs=2e-4) and x[3] == pytest.approx(speed, abs=1e-6)
    assert x[1] == pytest.approx(0.0) and x[2] == pytest.approx(0.0)


def test_compensator_predicts_odometry_age_plus_solve_time():
    """A robot driving along x, its odometry 50 ms old, the solve 20 ms: predicted 70 ms on."""
    comp = DelayCompensator(DelayConfig())
    comp.record(0.0, [0.4, 0.0, 0.0])               # from rest at t = 0
    measured_at, now = 0.5, 0.55
    pos, speed = straight_line(measured_at, 0.4)
    state = [pos, 0.0, 0.0, speed, 0.0, 0.0]
    out = comp.predict(state, measured_at, now, 0.02, TAU, 0.1)
    expected, expected_speed = straight_line(measured_at + 0.07, 0.4)
    assert comp.last_delay_s == pytest.approx(0.07)
    assert out[0] == pytest.approx(expected, abs=5e-4)
    assert out[3] == pytest.approx(expected_speed, abs=1e-4)
    # a new command sent at 0.52 s acts from then on
    comp.record(0.52, [0.0, 0.0, 0.0])
    braking = comp.predict(state, measured_at, now, 0.02, TAU, 0.1)
    assert braking[3] < out[3] and braking[0] < out[0]


def test_compensation_off_stale_or_without_history_leaves_the_state():
    state = np.array([1.0, 2.0, 0.3, 0.4, 0.0, 0.0])
    assert np.array_equal(DelayCompensator().predict(state, 0.0, 0.05, 0.0, TAU, 0.1), state)
    off = DelayCompensator(DelayConfig(compensate_odom_delay=False))
    off.record(0.0, [0.4, 0.0, 0.0])
    assert np.array_equal(off.predict(state, 0.0, 0.05, 0.0, TAU, 0.1), state)
    stale = DelayCompensator()
    stale.record(0.0, [0.4, 0.0, 0.0])
    assert np.array_equal(stale.predict(state, 0.0, 2.0, 0.0, TAU, 0.1), state)
    moved = stale.predict(state, 0.0, 0.05, math.nan, TAU, 0.1)  # NaN solve time: age only
    assert stale.last_delay_s == pytest.approx(0.05) and moved[0] > state[0]
