"""Plane geometry on paths, shared by the certificate, the demo and the benchmarks."""

import numpy as np


def wrap_angle(angle):
    """Angle(s) wrapped to [-pi, pi); works on floats and numpy arrays."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def arc_lengths(path) -> np.ndarray:
    """Cumulative arc length (K,) at each vertex of the polyline ``path`` (K, 2+)."""
    steps = np.diff(np.asarray(path, dtype=float)[:, :2], axis=0)
    return np.concatenate([[0.0], np.cumsum(np.hypot(steps[:, 0], steps[:, 1]))])


def points_at_arc_length(path, s, arc=None) -> np.ndarray:
    """
    Points (..., 2) of the polyline ``path`` at arc lengths ``s`` (clamped to its ends).

    ``arc``: the path's :func:`arc_lengths`, when the caller already has them.
    """
    path = np.asarray(path, dtype=float)
    arc = arc_lengths(path) if arc is None else arc
    return np.stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])], axis=-1)


def distance_to_polyline(points, path) -> np.ndarray:
    """
    Distance from each point to the polyline ``path`` (K, 2).

    ``points`` is one (2,) point or (P, 2) points; the result has the matching shape
    (a float, or a (P,) array). An empty path is infinitely far; a one-point path is
    that point.
    """
    pts = np.asarray(points, dtype=float)
    single = pts.ndim == 1
    pts = pts.reshape(-1, 2)
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(path) == 0:
        d = np.full(len(pts), np.inf)
    elif len(path) == 1:
        d = np.linalg.norm(pts - path[0], axis=1)
    else:
        a, ab = path[:-1], np.diff(path, axis=0)
        t = np.einsum('pkj,kj->pk', pts[:, None, :] - a[None], ab) / np.maximum(
            np.einsum('kj,kj->k', ab, ab), 1e-18)[None]
        proj = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
        d = np.min(np.linalg.norm(pts[:, None, :] - proj, axis=2), axis=1)
    return float(d[0]) if single else d
