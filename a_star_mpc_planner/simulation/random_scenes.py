"""
Seeded random obstacle scenes for the MPC controllers (tests and benchmarks).

A scene: a 5 m straight or arc local path, 1-3 obstacle points 0.5-2 m ahead of the
robot (on the path or beside it), a start speed of 0 to vx_max, and 1-8 people walking
across the path at constant velocity (their predictions, :func:`predictions`, are exact).
The generator is the scene test's (``test/control/mpc/test_random_scenes.py``) and the
safety benchmark's (``benchmarks/safety_table.py``).
"""

import math

import numpy as np


def make_scene(rng, vx_max: float = 0.45):
    """Return (state, path (K, 2), points (M, 2), walkers (P, 4) [x, y, vx, vy], radii)."""
    length = 5.0
    if rng.random() < 0.5:
        s = np.linspace(0.0, length, 51)
        path = np.column_stack([s, np.zeros_like(s)])
    else:
        radius = rng.choice([-1.0, 1.0]) * rng.uniform(2.5, 6.0)
        angle = np.linspace(0.0, length / abs(radius), 51)
        path = np.column_stack([abs(radius) * np.sin(angle),
                                np.sign(radius) * abs(radius) * (1.0 - np.cos(angle))])
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    arclength = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    points = []
    for _ in range(rng.integers(1, 4)):
        i = int(np.searchsorted(arclength, rng.uniform(0.5, 2.0)))
        side = rng.uniform(-0.25, 0.25) if rng.random() < 0.7 else rng.choice([-1, 1]) * \
            rng.uniform(0.35, 0.8)                 # on the path, or beside it
        points.append(path[i] + side * normal[i])
    walkers, radii = [], []
    for _ in range(rng.integers(1, 9)):
        i = int(np.searchsorted(arclength, rng.uniform(1.5, 4.5)))
        side = rng.choice([-1.0, 1.0])
        start = path[i] + side * rng.uniform(1.5, 3.0) * normal[i]
        velocity = -side * rng.uniform(0.1, 0.4) * normal[i]       # across the path
        walkers.append([*start, *velocity])
        radii.append(rng.uniform(0.15, 0.3))
    yaw = math.atan2(tangent[0, 1], tangent[0, 0])
    state = np.array([0.0, 0.0, yaw, rng.uniform(0.0, vx_max), 0.0, 0.0])
    return state, path, np.array(points), np.array(walkers), np.array(radii)


def predictions(walkers, radii, t0, stages, dt):
    """Return the walkers' discs (P, stages, 3) from ``t0``, stage k at t0 + k dt."""
    t = t0 + dt * np.arange(stages)
    xy = walkers[:, None, :2] + walkers[:, None, 2:] * t[None, :, None]
    return np.concatenate([xy, np.broadcast_to(radii[:, None, None], (len(radii), stages, 1))],
                          axis=2)
