"""Plane geometry on paths, shared by the certificate, the demo and the benchmarks."""

import numpy as np


def wrap_angle(angle):
    """Angle(s) wrapped to [-pi, pi); works on floats and numpy arrays."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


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
