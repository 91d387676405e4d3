"""The local path fit p(theta) and the errors from it (docs/MPCC.md section 1)."""

from dataclasses import dataclass
from functools import cached_property, lru_cache
import math
from typing import Sequence

import casadi as ca
import numpy as np


@dataclass
class PathFit:
    """Local path p(theta) = sum_j c_j (theta/L)^j, theta from the robot's closest point."""

    cx: np.ndarray            # (d+1,) x coefficients in normalised arc length tau
    cy: np.ndarray            # (d+1,) y coefficients
    length: float             # L: arc length of the fitted window [m]
    s_max: float              # upper bound of theta [m]
    status: str               # 'ok' or the degenerate case handled
    closest: np.ndarray       # (2,) closest point on the path
    remaining: float          # path length from the closest point to the end [m]
    fit_error_m: float        # max distance of the fit from the path samples in the window

    def point(self, theta) -> np.ndarray:
        """p(theta), shape (..., 2)."""
        tau = np.asarray(theta, dtype=float) / self.length
        out = np.empty(tau.shape + (2,))
        out[..., 0] = _horner(self.cx, tau)
        out[..., 1] = _horner(self.cy, tau)
        return out

    def tangent(self, theta) -> np.ndarray:
        """Return the unit tangent t(theta), shape (..., 2)."""
        tau = np.asarray(theta, dtype=float) / self.length
        dx, dy = _horner(self._dcx, tau), _horner(self._dcy, tau)
        norm = np.maximum(np.sqrt(dx * dx + dy * dy), 1e-9)
        out = np.empty(tau.shape + (2,))
        out[..., 0] = dx / norm
        out[..., 1] = dy / norm
        return out

    @cached_property
    def _dcx(self) -> np.ndarray:
        return _derivative(self.cx)

    @cached_property
    def _dcy(self) -> np.ndarray:
        return _derivative(self.cy)


def _derivative(coef: np.ndarray) -> np.ndarray:
    """Coefficients of d/dtau sum_j coef_j tau^j (numpy's polyder, without its overhead)."""
    return np.arange(1, len(coef)) * coef[1:] if len(coef) > 1 else np.zeros(1)


def _horner(coef: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Evaluate sum_j coef_j tau^j as numpy's polyval does (same operations, less overhead)."""
    value = coef[-1] + tau * 0
    for c in coef[-2::-1]:
        value = c + value * tau
    return value


def _line_fit(point: np.ndarray, direction: np.ndarray, degree: int, status: str,
              remaining: float) -> PathFit:
    """Fit a line through ``point`` along ``direction``, theta pinned at 0 (hold it)."""
    length = 1.0
    cx = np.zeros(degree + 1)
    cy = np.zeros(degree + 1)
    cx[0], cy[0] = point
    if degree >= 1:
        cx[1], cy[1] = direction * length
    return PathFit(cx, cy, length, 0.0, status, point.copy(), remaining, 0.0)


@lru_cache(maxsize=8)
def _unit_samples(samples: int) -> np.ndarray:
    """Return ``samples`` evenly spaced values in [0, 1] (read-only, np.linspace once)."""
    tau = np.linspace(0.0, 1.0, samples)
    tau.flags.writeable = False
    return tau


@lru_cache(maxsize=8)
def _unit_vandermonde(degree: int, samples: int) -> np.ndarray:
    """Return the Vandermonde matrix of :func:`_unit_samples` (read-only)."""
    vander = np.vander(_unit_samples(samples), degree + 1, increasing=True)
    vander.flags.writeable = False
    return vander


def _shorten_at_corner(path_z, cum, s0, length, corner_window_m, turn_rad=math.pi / 4):
    """
    Cut the fit window ``corner_window_m`` past the first sharp turn (> ``turn_rad``).

    ``path_z``: the path points as complex numbers x + iy, ``cum`` their arc lengths.
    """
    s = s0 + length * _unit_samples(60)
    step = np.diff(np.interp(s, cum, path_z))
    # heading of each step relative to the first one, in (-pi, pi]: until the first
    # turn past turn_rad it equals the unwrapped heading change, so the first index over
    # turn_rad is the same (and no unwrap is needed)
    turn = np.angle(step * step[0].conjugate())
    turned = np.flatnonzero(np.abs(turn) > turn_rad)
    if len(turned) == 0:
        return length
    return float(min(length, s[turned[0]] - s0 + corner_window_m))


def fit_path(position: Sequence[float], yaw: float, path, degree: int, window_m: float,
             reach_m: float, near_weight_m: float = 0.0, samples: int = 40,
             corner_window_m: float = 0.0) -> PathFit:
    """
    Fit the path ahead of the robot by normalised arc length (weighted Vandermonde LSQ).

    ``path``: (K, 2) or (K, 3) points (a third column, yaw, is ignored), assumed finite.
    The fit starts at the path's closest point to ``position`` and spans at most
    ``window_m`` of path; theta is bounded by ``s_max = min(remaining, reach_m)``.
    ``near_weight_m`` > 0 weights samples by exp(-s / near_weight_m) so the fit is exact
    near the robot; ``corner_window_m`` > 0 ends the window that far past the first
    turn sharper than 45 degrees (one cubic cannot hold a sharp corner over a long
    window). Degenerate cases (one point, all duplicates, path
    behind the robot) give a straight fit with s_max = 0: the robot holds the point.
    """
    pos = np.asarray(position, dtype=float)[:2]
    pts = np.asarray(path, dtype=float).reshape(len(path), -1)[:, :2]
    n_given = len(pts)
    seg = np.diff(pts, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    apart = seg_len > 1e-6
    duplicates = not apart.all()
    if duplicates:
        pts = pts[np.concatenate([[True], apart])]   # drop duplicate points
    single = len(pts) == 1
    if single:
        dist = float(np.linalg.norm(pts[0] - pos))
        if dist < 1e-3:
            heading = np.array([math.cos(yaw), math.sin(yaw)])
            return _line_fit(pts[0], heading, degree, 'at_goal', 0.0)
        pts = np.vstack([pos, pts[0]])               # one point: a line robot -> goal
    if duplicates or single:
        seg = np.diff(pts, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.zeros(len(pts))                         # geometry.arc_lengths, from seg
    np.cumsum(seg_len, out=cum[1:])
    # closest point on each segment (np.minimum/maximum: np.clip, cheaper)
    t = np.minimum(np.maximum(np.einsum('ij,ij->i', pos - pts[:-1], seg) / seg_len ** 2,
                              0.0), 1.0)
    proj = pts[:-1] + t[:, None] * seg
    gap = proj - pos
    i = int(np.argmin(np.einsum('ij,ij->i', gap, gap)))
    s0 = cum[i] + t[i] * seg_len[i]
    remaining = float(cum[-1] - s0)
    closest = proj[i]
    if remaining < 1e-3:
        status = 'path_behind_robot' if not single else 'at_goal'
        return _line_fit(pts[-1], seg[-1] / seg_len[-1], degree, status, 0.0)
    length = float(min(remaining, window_m))
    path_z = pts[:, 0] + 1j * pts[:, 1]              # complex: one np.interp for x and y
    if corner_window_m > 0.0:
        length = _shorten_at_corner(path_z, cum, s0, length, corner_window_m)
    vander = _unit_vandermonde(degree, samples)
    s = _unit_samples(samples) * length
    xy = np.interp(s0 + s, cum, path_z).view(float).reshape(samples, 2)  # the path at s0 + s
    weights = np.exp(-s / near_weight_m) if near_weight_m > 0 else np.ones_like(s)
    weights[0] = 10.0 * weights.max()                # pin the start at the closest point
    weighted = vander.T * weights                    # weighted least squares, normal equations
    coef = np.linalg.solve(weighted @ vander, weighted @ xy)
    miss = vander @ coef - xy
    fit_error = float(np.hypot(miss[:, 0], miss[:, 1]).max())
    if single:
        status = 'single_point_goal'
    elif n_given < degree + 1 or duplicates:
        status = 'short_or_duplicate_path_resampled'
    else:
        status = 'ok'
    return PathFit(coef[:, 0].copy(), coef[:, 1].copy(), length,
                   float(min(length, reach_m)), status, closest, remaining, fit_error)


def poly_expr(coef, theta, length):
    """p(theta) and dp/dtheta for symbolic coefficients (casadi), tau = theta / L."""
    tau = theta / length
    value = coef[0]
    deriv = 0
    power = 1
    for j in range(1, coef.shape[0]):
        deriv = deriv + j * coef[j] * power / length
        power = power * tau
        value = value + coef[j] * power
    return value, deriv


def path_errors(px, py, ref_x, ref_y, cos_phi, sin_phi):
    """
    Contouring and lag errors (docs/MPCC.md section 1) of (px, py) from a reference point.

    ``(cos_phi, sin_phi)`` is the path's unit tangent there. Works on casadi symbols and
    on numpy arrays. Returns ``(e_c, e_l)``: lateral (perpendicular to the path, positive
    to the right) and longitudinal (along the path).
    """
    ex, ey = px - ref_x, py - ref_y
    return sin_phi * ex - cos_phi * ey, cos_phi * ex + sin_phi * ey


def poly_path_reference(cx, cy, length, theta):
    """Symbolic p(theta) and its unit tangent: ``(xr, yr, cos_phi, sin_phi)`` (spec A.3)."""
    xr, dxr = poly_expr(cx, theta, length)
    yr, dyr = poly_expr(cy, theta, length)
    norm = ca.sqrt(dxr ** 2 + dyr ** 2 + 1e-9)
    return xr, yr, dxr / norm, dyr / norm
