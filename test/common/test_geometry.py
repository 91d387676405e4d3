"""Path geometry helpers."""

from a_star_mpc_planner.common.geometry import distance_to_polyline
import numpy as np
import pytest


def test_distance_to_polyline_single_points():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    assert distance_to_polyline(np.array([1.0, 0.5]), path) == pytest.approx(0.5)
    assert distance_to_polyline(np.array([3.0, 3.0]), path) == pytest.approx(np.sqrt(2.0))
    assert distance_to_polyline(np.array([-1.0, 0.0]), path) == pytest.approx(1.0)


def test_distance_to_polyline_many_points_and_degenerate_paths():
    path = np.array([[0.0, 0.0], [2.0, 0.0]])
    d = distance_to_polyline(np.array([[1.0, -0.25], [2.0, 0.0], [4.0, 0.0]]), path)
    np.testing.assert_allclose(d, [0.25, 0.0, 2.0])
    assert distance_to_polyline(np.array([0.0, 0.0]), np.zeros((0, 2))) == np.inf
    assert distance_to_polyline(np.array([3.0, 4.0]), np.zeros((1, 2))) == pytest.approx(5.0)
    # a repeated vertex (zero-length segment) is no division by zero
    assert distance_to_polyline(np.array([1.0, 1.0]), np.array([[1.0, 0.0], [1.0, 0.0]])) \
        == pytest.approx(1.0)
