"""The geometry exists once, compiled (sfm_env.kernels.geometry) and in numpy (sfm_env.geometry):
the two forms agree."""
import numpy as np
import pytest
from numba import njit

from sfm_env import geometry
from sfm_env.kernels import geometry as compiled

rng = np.random.default_rng(0)
POINTS = rng.uniform(-3.0, 3.0, (500, 2))
SEGMENTS = [np.array([[-1.0, -0.5], [1.5, 0.7]]), np.array([[0.0, 0.0], [0.0, 2.0]]), np.array([[1.0, 1.0], [1.0, 1.0]])]


@njit
def _compiled_distances(points, seg, projection):
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        _, _, out[i], _ = compiled.wall_vector(points[i, 0], points[i, 1], seg[0, 0], seg[0, 1], seg[1, 0], seg[1, 1],
                                               projection)
    return out


@njit
def _compiled_periodic(values, period):
    wrapped = np.empty_like(values)
    images = np.empty_like(values)
    for i in range(values.shape[0]):
        wrapped[i] = compiled.wrap(values[i], period)
        images[i] = compiled.minimum_image(values[i], period)
    return wrapped, images


@njit
def _compiled_sides(points, seg):
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        out[i] = compiled.side_of_line(points[i, 0], points[i, 1], seg[0, 0], seg[0, 1], seg[1, 0], seg[1, 1])
    return out


@pytest.mark.parametrize("seg", SEGMENTS, ids=["oblique", "vertical", "point"])
def test_point_segment_distance(seg):
    np.testing.assert_allclose(_compiled_distances(POINTS, seg, False), geometry.point_segment_distance(POINTS, seg),
                               rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("seg", SEGMENTS[:2], ids=["oblique", "vertical"])
def test_projection_distance_and_side(seg):
    np.testing.assert_allclose(_compiled_distances(POINTS, seg, True), geometry.projection_distance(POINTS, seg),
                               rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(_compiled_sides(POINTS, seg), geometry.side_of_line(POINTS, seg), rtol=1e-13,
                               atol=1e-15)


@pytest.mark.parametrize("period", [0.0, 7.5])
def test_wrap_and_minimum_image(period):
    values = rng.uniform(-40.0, 40.0, 1000)
    wrapped, images = _compiled_periodic(values, period)
    np.testing.assert_array_equal(wrapped, geometry.wrap_x(values, period=period or None))
    np.testing.assert_array_equal(images, geometry.minimum_image_x(values, period=period or None))
    if period:
        assert ((wrapped >= 0) & (wrapped < period)).all() and (np.abs(images) <= period / 2).all()
