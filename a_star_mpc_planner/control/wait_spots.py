"""
Where YIELD waits: the spots round the robot and their predicted gap over the transit.

:func:`candidate_spots` gives the robot's place, the full and half sidesteps of
``yield_step_m`` (eight directions) and rings of spots to the sides further out, every
``yield_step_m`` from twice it up to ``yield_search_m``. :func:`transit` rolls out, stage
by stage, where the robot is while it goes straight to each spot the way
:meth:`~.yielding.YieldBehaviour._command_to` drives it there (proportional, within the
speed its body direction allows: forward faster than sideways, backwards at
``yield_reverse_mps``; turning to face the spot at the turn-rate limit while more than a
half step away, never backwards) and then waits there. :func:`spot_scores` scores each
spot by the least predicted gap to the people along that transit and to the static points
along the straight line, so that a spot across a lane counts only when the robot can get
there between the people. Plain vectorised numpy (a few dozen spots x the horizon's stages).
"""

import math

import numpy as np

from ..common.frames import body_to_fixed
from ..common.geometry import wrap_angle

# Sidestep directions in the body frame [rad]; backwards ones at yield_reverse_mps.
STEP_DIRECTIONS = np.radians([90.0, -90.0, 45.0, -45.0, 0.0, 180.0, 135.0, -135.0])
# Directions of the rings of spots further out (body frame) [rad]: to the sides, out of a
# lane (not on into the crossing ahead, nor far back at the slow reverse speed).
RING_DIRECTIONS = np.radians([45.0, 67.5, 90.0, 112.5, 135.0,
                              -45.0, -67.5, -90.0, -112.5, -135.0])
DEFAULT_OMEGA_MAX = 1.0       # turn-rate limit [rad/s] when the limits do not give one


def candidate_spots(state, step_m: float, search_m: float) -> np.ndarray:
    """Return the spots to score (S, 2): here first, the sidesteps, then the rings."""
    unit = np.column_stack([np.cos(STEP_DIRECTIONS), np.sin(STEP_DIRECTIONS)])
    offsets = [step_m * unit, 0.5 * step_m * unit]                   # full and half steps
    ring = np.column_stack([np.cos(RING_DIRECTIONS), np.sin(RING_DIRECTIONS)])
    radius = 2.0 * step_m
    while radius <= search_m + 1e-9:
        offsets.append(radius * ring)
        radius += step_m
    return np.vstack([np.asarray(state[:2], dtype=float), body_to_fixed(np.vstack(offsets),
                                                                        state[:3])])


def allowed_speed(angle, vx_max: float, vy_max: float, reverse: float) -> np.ndarray:
    """Return the fastest speed in body direction ``angle`` [rad] within the box limits."""
    c, s = np.abs(np.cos(angle)), np.abs(np.sin(angle))
    forward = np.where(np.cos(angle) >= 0.0, vx_max, reverse)
    with np.errstate(divide='ignore'):
        return np.minimum(np.where(c > 1e-9, forward / np.maximum(c, 1e-12), np.inf),
                          np.where(s > 1e-9, vy_max / np.maximum(s, 1e-12), np.inf))


def transit(state, spots, n_stages: int, dt: float, limits, gain: float, reverse: float,
            turn_above_m: float) -> np.ndarray:
    """
    Return where the robot is at each stage going to each spot and waiting there (S, K, 2).

    ``limits``: ``(vx_max, vy_max, dt[, omega_max])``.
    """
    here = np.asarray(state[:2], dtype=float)
    delta = spots - here
    distance = np.hypot(delta[:, 0], delta[:, 1])
    omega = limits[3] if len(limits) > 3 else DEFAULT_OMEGA_MAX
    error = wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - state[2])   # body bearing
    turns = np.abs(error) <= 0.5 * math.pi + 1e-6
    done = np.zeros(len(spots))
    share = np.zeros((len(spots), n_stages))
    for k in range(1, n_stages):
        remaining = distance - done
        speed = np.minimum(allowed_speed(error, limits[0], limits[1], reverse),
                           gain * remaining)
        done = np.minimum(distance, done + speed * dt)
        share[:, k] = done / np.maximum(distance, 1e-9)
        turning = turns & (remaining > turn_above_m)
        error = np.where(turning, error - np.sign(error) * np.minimum(
            np.abs(error), np.minimum(omega, gain * np.abs(error)) * dt), error)
    return here + share[..., None] * delta[:, None, :]


def segment_gaps(start, ends, points) -> np.ndarray:
    """Return each point's least distance to each segment ``start`` -> end (S, M)."""
    direction = ends - start                                        # (S, 2)
    length2 = np.maximum(np.einsum('sd,sd->s', direction, direction), 1e-12)
    rel = points - start                                            # (M, 2)
    along = np.clip(rel @ direction.T / length2, 0.0, 1.0).T        # (S, M)
    nearest = start + along[..., None] * direction[:, None, :]
    return np.hypot(points[None, :, 0] - nearest[..., 0], points[None, :, 1] - nearest[..., 1])


def spot_scores(path, discs, static, robot_radius: float, clearance: float) -> np.ndarray:
    """
    Least predicted gap of the robot disc to the people along each transit ``path`` (S, K, 2).

    A spot whose gap to the static points is below ``clearance``, or whose straight line
    comes closer to them than that (or than the robot is now, when nearer), scores -inf.
    """
    score = np.full(len(path), np.inf)
    stages = min(path.shape[1], discs.shape[1]) if len(discs) else 0
    if stages:
        d = np.hypot(path[:, None, :stages, 0] - discs[None, :, :stages, 0],
                     path[:, None, :stages, 1] - discs[None, :, :stages, 1])
        score = (d - discs[None, :, :stages, 2]).min(axis=(1, 2)) - robot_radius
    if len(static):
        start, spots = path[0, 0], path[:, -1]
        reach = float(np.hypot(*(spots - start).T).max()) + robot_radius + clearance
        near = static[np.hypot(*(static - start).T) <= reach + 1e-9]
        if len(near):
            walls = np.hypot(*(spots[:, None, :] - near[None]).transpose(2, 0, 1))
            static_gap = walls.min(axis=1) - robot_radius
            line_gap = segment_gaps(start, spots, near).min(axis=1) - robot_radius
            here_gap = float(np.hypot(*(near - start).T).min()) - robot_radius
            blocked = ((static_gap < clearance)
                       | (line_gap < min(clearance, here_gap) - 1e-3))
            score = np.where(blocked, -np.inf, np.minimum(score, static_gap))
    return score
