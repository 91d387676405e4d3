"""Obstacles: the points the barrier sees, the barrier B(d) (spec A.5), and stop-short."""

import math
from typing import Sequence, Tuple

import casadi as ca
import numpy as np

from .path_fit import PathFit

# Far sentinel for unused obstacle slots: its barrier term is exp(-alpha * 1e3) ~ 0.
SENTINEL_DISTANCE_M = 1.0e3


def select_obstacles(position: Sequence[float], points, slots: int) -> Tuple[np.ndarray, int]:
    """
    Pick at most ``slots`` points covering every direction around the robot.

    The circle is cut into ``slots`` angular sectors and the nearest point in each
    sector is taken; leftover slots go to the nearest remaining points. Returns a
    (slots, 2) array (unused slots hold far sentinels) and the number of real points.
    Non-finite rows are ignored.
    """
    pos = np.asarray(position, dtype=float)[:2]
    out = np.empty((slots, 2))
    out[:] = pos + SENTINEL_DISTANCE_M
    if points is None or slots == 0:
        return out, 0
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    finite = np.isfinite(pts).all(axis=1)
    if not finite.all():
        pts = pts[finite]
    if len(pts) == 0:
        return out, 0
    rel = pts - pos
    dist = np.hypot(rel[:, 0], rel[:, 1])
    sector = ((np.arctan2(rel[:, 1], rel[:, 0]) + math.pi) / (2 * math.pi) * slots).astype(int)
    np.minimum(sector, slots - 1, out=sector)
    order = np.lexsort((dist, sector))               # by sector, then distance
    by_sector = sector[order]
    first = np.empty(len(order), dtype=bool)         # the nearest point of its sector
    first[0] = True
    np.not_equal(by_sector[1:], by_sector[:-1], out=first[1:])
    chosen = order[first]
    if len(chosen) < slots:
        rest = order[~first]
        rest = rest[np.argsort(dist[rest])][:slots - len(chosen)]
        chosen = np.concatenate([chosen, rest])
    chosen = chosen[:slots]
    out[:len(chosen)] = pts[chosen]
    return out, len(chosen)


def barrier(d, weight, alpha, radius):
    """B(d) = W/2 (1 - tanh(alpha/2 (d - r))) + 2 W max(0, r - d)^2 (spec A.5)."""
    return (0.5 * weight * (1.0 - ca.tanh(0.5 * alpha * (d - radius)))
            + 2.0 * weight * ca.fmax(0.0, radius - d) ** 2)


def obstacle_cost(px, py, obstacles, weight, alpha, radius):
    """Sum of the barrier over the (M, 2) symbolic obstacle points at position (px, py)."""
    return _barrier_sum(px, py, obstacles, weight, alpha, lambda i: radius)


def _barrier_sum(px, py, centres, weight, alpha, radius_of):
    """Sum B(d_i) over the rows of ``centres`` (x, y first), with radius ``radius_of(i)``."""
    total = 0
    for i in range(centres.shape[0]):
        d = ca.sqrt((px - centres[i, 0]) ** 2 + (py - centres[i, 1]) ** 2 + 1e-9)
        total = total + barrier(d, weight, alpha, radius_of(i))
    return total


def pack_obstacle_slots(predictions: np.ndarray, slots: int,
                        robot_xy: Sequence[float] = (0.0, 0.0)) -> Tuple[np.ndarray, int]:
    """
    Pack predictions (n, N+1, 3) into ``slots`` fixed slots: (slots, N+1, 3) and the count used.

    ``robot_xy``: the robot's position (2,), or its guessed position at each stage
    (N+1, 2). When there are more tracks than slots, each stage keeps the discs nearest the
    robot *at that stage* (least distance minus radius): with a per-stage guess these are
    the people the robot would reach first, so a fourth person coming at it is never
    left out for one farther on that stage. With one position, the discs coming closest to
    it over the horizon fill every stage. Unused slots hold a far sentinel,
    ``SENTINEL_DISTANCE_M`` from the robot in x and y with radius 0.
    """
    predictions = np.asarray(predictions, dtype=float)
    stages = predictions.shape[1] if predictions.ndim == 3 else 1
    robot = np.asarray(robot_xy, dtype=float).reshape(-1, 2)
    out = np.zeros((slots, stages, 3))
    out[:, :, :2] = robot[0] + SENTINEL_DISTANCE_M
    if predictions.ndim != 3 or len(predictions) == 0 or slots == 0:
        return out, 0
    if len(robot) == 1:
        gap = (np.hypot(predictions[..., 0] - robot[0, 0], predictions[..., 1] - robot[0, 1])
               - predictions[..., 2]).min(axis=1)
        chosen = np.argsort(gap, kind='stable')[:slots]
        out[:len(chosen)] = predictions[chosen]
        return out, len(chosen)
    at = robot[np.minimum(np.arange(stages), len(robot) - 1)]              # (N+1, 2)
    gap = (np.hypot(predictions[..., 0] - at[None, :, 0], predictions[..., 1] - at[None, :, 1])
           - predictions[..., 2])                                           # (n, N+1)
    chosen = np.argsort(gap, axis=0, kind='stable')[:slots]                 # (used, N+1)
    used = len(chosen)
    out[:used] = predictions[chosen, np.arange(stages)[None, :]]
    return out, used


def moving_obstacle_cost(px, py, discs, weight, alpha, margin):
    """
    Sum of the barrier over the (K, 3) symbolic discs [x, y, radius] of one stage.

    A disc's barrier radius is its (inflated) radius plus ``margin`` (the robot radius
    plus clearance, ``obs_r``), so a disc of radius 0 is barred like an obstacle point.
    """
    return _barrier_sum(px, py, discs, weight, alpha, lambda i: discs[i, 2] + margin)


def stop_short_distance(fit: PathFit, obstacles: np.ndarray, n_used: int,
                        clearance: float) -> float:
    """
    Arc length along the fit where it first comes within ``clearance`` of an obstacle.

    Used by the cold guess so the initial plan stops short of obstacles on the path.
    Returns ``fit.s_max`` when the path is clear.
    """
    if n_used == 0 or fit.s_max <= 0.0:
        return fit.s_max
    s = np.linspace(0.0, fit.s_max, 60)
    p = fit.point(s)
    d = np.min(np.linalg.norm(p[:, None, :] - obstacles[None, :n_used, :], axis=2), axis=1)
    hit = np.nonzero(d < clearance)[0]
    if len(hit) == 0:
        return fit.s_max
    return float(max(0.0, s[hit[0]] - 0.5 * clearance))


# How far below the barrier radius an accepted plan may pass an obstacle [m].
CLEARANCE_TOLERANCE_M = 0.02


def clearance_shortfall(xy: np.ndarray, brake_xy: np.ndarray, points: np.ndarray,
                        discs: np.ndarray, radius: float) -> Tuple[float, str]:
    """
    How far a plan comes inside the barrier radius beyond what braking would, and where.

    ``xy`` (N+1, 2): the plan's positions; ``brake_xy`` (N+1, 2): the positions of a
    zero command from the same state (:func:`.lag_model.hold_command_positions`);
    ``points`` (M, 2): the obstacle points of the solve; ``discs`` (N+1, K, 3): its
    predicted discs [x, y, radius] per stage (a disc is named by its column). The gap to
    an obstacle is the centre distance minus its radius; each stage must keep
    ``min(radius, braking's gap)``: an obstacle already inside the radius may only be
    moved away from. Returns the worst shortfall [m] (<= 0: clear) and a text naming it
    ('' when clear).
    """
    worst, where = -math.inf, ''
    xy = np.asarray(xy, dtype=float)[:, :2]
    brake = np.asarray(brake_xy, dtype=float)[:, :2]
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts):
        gap = _distances(xy, pts[:, 0], pts[:, 1])                         # (N+1, M)
        need = np.minimum(radius, _distances(brake, pts[:, 0], pts[:, 1]))
        short = need - gap
        k, i = np.unravel_index(int(np.argmax(short)), short.shape)
        worst = float(short[k, i])
        where = f'point ({pts[i, 0]:.2f}, {pts[i, 1]:.2f}) at {gap[k, i]:.3f} m, stage {k}'
    d = np.asarray(discs, dtype=float) if discs is not None else np.zeros((0, 0, 3))
    if d.size:
        cx, cy, r = d[:, :, 0], d[:, :, 1], d[:, :, 2]                       # (N+1, K)
        gap = _distances(xy, cx, cy) - r
        need = np.minimum(radius, _distances(brake, cx, cy) - r)
        short = need - gap
        k, i = np.unravel_index(int(np.argmax(short)), short.shape)
        if short[k, i] > worst:
            worst = float(short[k, i])
            where = f'moving obstacle {i} at {gap[k, i]:.3f} m gap, stage {k}'
    return worst, where if worst > 0.0 else ''


def _distances(xy: np.ndarray, cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
    """Distances from the positions ``xy`` (N+1, 2) to centres (M,) or (N+1, M): (N+1, M)."""
    dx, dy = xy[:, 0, None] - cx, xy[:, 1, None] - cy
    return np.sqrt(dx * dx + dy * dy)
