"""The camera model and the renderer, against hand-computed pixels."""

import numpy as np
import pytest

from pegtutor.render import Camera, SceneRenderer
from pegtutor.scene import COLORS, default_scene


def test_orthographic_camera_by_hand():
    s = default_scene()
    cam = Camera.orthographic(s, width_px=220)  # 1.1 m across: 200 px per metre
    assert cam.size == (220, 200)
    np.testing.assert_allclose(cam.world_to_pixel(np.array([0.0, 1.0])), [10.0, 0.0])
    np.testing.assert_allclose(cam.world_to_pixel(np.array([1.0, 0.0])), [210.0, 200.0])
    pts = np.random.default_rng(0).uniform(0, 1, (50, 2))
    np.testing.assert_allclose(cam.pixel_to_world(cam.world_to_pixel(pts)), pts, atol=1e-12)
    assert cam.metres_per_pixel(s.target) == pytest.approx(1 / 200)


def test_calibration_recovers_a_perspective_camera():
    H = np.array([[300.0, 40.0, 20.0], [10.0, -250.0, 260.0], [0.05, 0.2, 1.0]])
    true = Camera(H, (320, 300))
    world = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.3, 0.6], [0.8, 0.2]])
    est = Camera.from_point_pairs(world, true.world_to_pixel(world), (320, 300))
    probe = np.random.default_rng(1).uniform(0, 1, (100, 2))
    np.testing.assert_allclose(est.world_to_pixel(probe), true.world_to_pixel(probe), atol=1e-6)


def test_calibration_rejects_bad_input():
    with pytest.raises(ValueError, match="at least 4"):
        Camera.from_point_pairs(np.zeros((3, 2)), np.zeros((3, 2)), (10, 10))
    with pytest.raises(ValueError, match="shape"):
        Camera.from_point_pairs(np.zeros((4, 3)), np.zeros((4, 2)), (10, 10))


def test_block_drawn_where_the_camera_says():
    s = default_scene()
    r = SceneRenderer(s, Camera.orthographic(s, 440), show_target=False)
    img = r.frame(np.array([0.3, 0.7]))
    mask = np.all(img == COLORS["block"], axis=-1)
    ys, xs = np.nonzero(mask)
    u, v = r.camera.world_to_pixel(np.array([0.3, 0.7]))
    # the block is 0.05 m = 20 px; its fully covered pixels are centred on the projection
    assert abs(xs.mean() - u) < 0.6 and abs(ys.mean() - v) < 0.6
    assert 18 <= xs.max() - xs.min() + 1 <= 21
    # the table is table-coloured below its surface
    u, v = np.round(r.camera.world_to_pixel(np.array([0.2, 0.2]))).astype(int)
    assert tuple(img[v, u]) == COLORS["table"]
    with pytest.raises(ValueError, match="finite"):
        r.frame(np.array([np.nan, 0.5]))
