"""The frame rules for obstacle points (no tf2)."""

import math

import numpy as np

from a_star_mpc_planner.common.frames import body_to_fixed, points_to_fixed_frame

POSE = (2.0, 3.0, math.pi / 2)          # robot at (2, 3) facing +y


def test_body_to_fixed_rotates_then_translates():
    out = body_to_fixed([[1.0, 0.0]], POSE)
    np.testing.assert_allclose(out, [[2.0, 4.0]], atol=1e-12)


def test_fixed_frame_and_empty_frame_points_are_kept():
    for frame in ('map', ''):
        out, reason = points_to_fixed_frame([[5.0, 6.0]], frame, 'map', 'base_link', POSE)
        assert reason == ''
        np.testing.assert_allclose(out, [[5.0, 6.0]])


def test_robot_frame_points_move_with_the_pose():
    out, reason = points_to_fixed_frame([[1.0, 0.0]], 'base_link', 'map', 'base_link', POSE)
    assert reason == ''
    np.testing.assert_allclose(out, [[2.0, 4.0]], atol=1e-12)


def test_sensor_frame_points_go_through_the_mounting_offset():
    # a laser 0.5 m ahead of the robot centre, turned to look left
    out, reason = points_to_fixed_frame([[1.0, 0.0]], 'laser', 'map', 'base_link', POSE,
                                        sensor_frame='laser',
                                        sensor_offset=(0.5, 0.0, math.pi / 2))
    assert reason == ''
    # in the robot frame: (0.5, 1.0); the robot faces +y, so that is (2 - 1, 3 + 0.5)
    np.testing.assert_allclose(out, [[1.0, 3.5]], atol=1e-12)


def test_an_unknown_frame_is_refused_with_the_known_frames_named():
    out, reason = points_to_fixed_frame([[1.0, 0.0]], 'camera', 'map', 'base_link', POSE,
                                        sensor_frame='laser')
    assert out is None
    assert '"camera"' in reason and '"map"' in reason and '"base_link"' in reason
    assert '"laser"' in reason
