"""
The controllers' per-solve shortcuts give numpy's own numbers.

Bit for bit where they can: the acados RTI closed loop amplifies a last-ulp change of its
inputs to ~1e-9 in the commands within 170 steps (benchmarks/same_solutions.py). The path
fit solves its normal equations, which equal the plain least-squares fit to rounding.
"""

import math

import numpy as np
from numpy.polynomial import polynomial as P

from a_star_mpc_planner.common.geometry import arc_lengths
from a_star_mpc_planner.control.mpc.obstacles import select_obstacles, SENTINEL_DISTANCE_M
from a_star_mpc_planner.control.mpc.ocp import ParamLayout
from a_star_mpc_planner.control.mpc.path_fit import fit_path, PathFit


def test_fit_point_and_tangent_equal_numpy_polyval_exactly():
    rng = np.random.default_rng(3)
    for degree in (0, 1, 3, 7):
        fit = PathFit(rng.normal(size=degree + 1), rng.normal(size=degree + 1), 2.7, 2.0,
                      'ok', np.zeros(2), 2.7, 0.0)
        theta = np.linspace(0.0, 2.7, 51)
        tau = theta / fit.length
        point = np.stack([P.polyval(tau, fit.cx), P.polyval(tau, fit.cy)], axis=-1)
        d = np.stack([P.polyval(tau, P.polyder(fit.cx)), P.polyval(tau, P.polyder(fit.cy))],
                     axis=-1)
        tangent = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-9)
        assert np.array_equal(fit.point(theta), point)
        assert np.array_equal(fit.tangent(theta), tangent)
        assert fit.point(0.5).shape == (2,) and fit.tangent(0.5).shape == (2,)


def test_fit_path_arc_lengths_match_geometry_and_corner_cut_still_works():
    corner = np.vstack([np.column_stack([np.linspace(0, 2.5, 26), np.zeros(26)]),
                        np.column_stack([np.full(25, 2.5), np.linspace(0.1, 2.5, 25)])])
    straight = fit_path([0.0, 0.0], 0.0, corner[:20], 3, 3.0, 2.75)
    assert math.isclose(straight.remaining, arc_lengths(corner[:20])[-1], abs_tol=1e-12)
    cut = fit_path([1.0, 0.0], 0.0, corner, 3, 3.0, 2.75, corner_window_m=0.8)
    uncut = fit_path([1.0, 0.0], 0.0, corner, 3, 3.0, 2.75)
    assert uncut.length == 3.0
    assert 1.5 + 0.8 - 0.1 < cut.length < 1.5 + 0.8 + 0.1   # turn 1.5 m ahead, + 0.8 m
    assert cut.status == 'ok' and math.isfinite(cut.fit_error_m)
    doubled = fit_path([1.0, 0.0], 0.0, np.repeat(corner, 2, axis=0), 3, 3.0, 2.75,
                       corner_window_m=0.8)                  # every point twice: dropped
    assert doubled.status == 'short_or_duplicate_path_resampled'
    assert np.array_equal(doubled.cx, cut.cx) and np.array_equal(doubled.cy, cut.cy)


def reference_fit(path, vertex, degree, window_m, near_weight_m, samples=40):
    """Fit the weighted Vandermonde polynomial by numpy's lstsq, from path vertex ``vertex``."""
    cum = arc_lengths(path)
    length = min(window_m, cum[-1] - cum[vertex])
    s = np.linspace(0.0, length, samples)
    xy = np.column_stack([np.interp(cum[vertex] + s, cum, path[:, 0]),
                          np.interp(cum[vertex] + s, cum, path[:, 1])])
    vander = np.vander(s / length, degree + 1, increasing=True)
    weights = np.exp(-s / near_weight_m)
    weights[0] = 10.0 * weights.max()
    sw = np.sqrt(weights)[:, None]
    return np.linalg.lstsq(vander * sw, xy * sw, rcond=None)[0], length


def test_fit_path_equals_the_least_squares_fit():
    x = np.linspace(0.0, 6.0, 61)
    path = np.column_stack([x, 0.7 * np.sin(x)])
    for vertex in (0, 20, 44):                      # the robot on a vertex: theta = 0 there
        fit = fit_path(path[vertex], 0.0, path, 3, 3.0, 2.75, near_weight_m=1.5)
        coef, length = reference_fit(path, vertex, 3, 3.0, 1.5)
        assert fit.status == 'ok' and math.isclose(fit.length, length, rel_tol=1e-12)
        np.testing.assert_allclose(fit.cx, coef[:, 0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(fit.cy, coef[:, 1], rtol=0, atol=1e-10)


def reference_select(position, points, slots):
    """Return the selection as the previous code made it (lexsort, lists)."""
    pos = np.asarray(position, dtype=float)[:2]
    out = np.tile(pos + SENTINEL_DISTANCE_M, (slots, 1))
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    rel = pts - pos
    dist = np.hypot(rel[:, 0], rel[:, 1])
    sector = ((np.arctan2(rel[:, 1], rel[:, 0]) + math.pi) / (2 * math.pi) * slots).astype(int)
    sector = np.minimum(sector, slots - 1)
    order = np.lexsort((dist, sector))
    first = np.ones(len(order), dtype=bool)
    first[1:] = sector[order][1:] != sector[order][:-1]
    chosen = list(order[first])
    if len(chosen) < slots:
        rest = order[~first]
        chosen.extend(rest[np.argsort(dist[rest])][:slots - len(chosen)])
    chosen = np.array(chosen[:slots], dtype=int)
    out[:len(chosen)] = pts[chosen]
    return out, len(chosen)


def test_select_obstacles_is_the_same_selection_in_the_same_order():
    rng = np.random.default_rng(5)
    for n, slots in ((1, 14), (5, 14), (91, 14), (300, 40), (20, 1)):
        points = rng.uniform(-3, 3, size=(n, 2))
        if n > 3:
            points[2] = [np.nan, 1.0]               # ignored
            points[3] = points[4]                   # a tie
        got, used = select_obstacles([0.2, -0.1], points, slots)
        want, want_used = reference_select([0.2, -0.1], points, slots)
        assert used == want_used and np.array_equal(got, want)


def test_pack_fills_shared_blocks_on_every_stage_and_per_stage_blocks_per_stage():
    layout = ParamLayout()
    layout.add('w', 1)
    layout.add('R', 3)
    layout.add('k', 1, per_stage=True)
    layout.add('obs', 2, 2)
    layout.add('i', 1)
    out = layout.pack({'w': 2.5, 'R': [1, 2, 3], 'k': np.arange(4.0),
                       'obs': np.array([[1.0, 2.0], [3.0, 4.0]]), 'i': 7}, 4)
    assert np.array_equal(out, np.column_stack([
        np.full(4, 2.5), np.tile([1.0, 2.0, 3.0], (4, 1)), np.arange(4.0),
        np.tile([1.0, 2.0, 3.0, 4.0], (4, 1)), np.full(4, 7.0)]))
