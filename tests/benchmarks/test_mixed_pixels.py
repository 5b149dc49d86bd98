"""benchmarks.mixed_pixels: a time-of-flight camera's mixed pixels at the depth edges of a depth
image."""

import numpy as np

from benchmarks.mixed_pixels import mixed_pixels, pixel_rays


def _image(depth: np.ndarray) -> np.ndarray:
    """A pinhole camera's organized cloud of a depth image (NaN: no depth)."""
    row, column = np.indices(depth.shape)
    rays = np.stack([(column - 10) * 0.002, (row - 10) * 0.002, np.ones(depth.shape)], axis=-1)
    return rays * depth[..., None]


def test_mixed_pixels_lie_between_an_edges_two_sides_on_the_nearer_sides_lines_of_sight():
    depth = np.where(np.arange(20) < 10, 1.0, 1.3)[None, :].repeat(20, axis=0)  # a step
    depth[:, 10:13] = np.nan  # and a shadow beside it, as a structured-light camera leaves
    image = _image(depth)
    found = mixed_pixels(image, np.random.default_rng(0), rate=1.0, width=2)
    assert len(found) == 20 * 2  # two per row; no column crosses an edge
    assert np.all((found[:, 2] > 1.0) & (found[:, 2] < 1.3))
    columns = found[:, 0] / found[:, 2] / 0.002 + 10
    assert np.allclose(np.sort(np.unique(np.round(columns, 6))), [9, 10])  # the edge and past it
    assert len(mixed_pixels(image, np.random.default_rng(0), rate=0.0, width=2)) == 0


def test_pixel_rays_are_the_pinholes_where_depth_is_missing_too():
    depth = np.full((20, 20), 1.5)
    depth[5:8, 3:9] = np.nan
    rays = pixel_rays(_image(depth))
    assert np.allclose(rays, _image(np.ones((20, 20))))
