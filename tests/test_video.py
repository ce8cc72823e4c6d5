"""Tests of pegtutor.video and pegtutor.demo against ground truth.

The shipped demo videos carry their ground truth (the block's centre per frame, how much of
it is visible, where the distractor is), so the tracker is graded on exactly the files the
course ships.  Synthetic frames with a known square test the pieces one by one.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from pegtutor.demo import ASSETS, DemoRecipe, demo_cells, load_truth, record_demo
from pegtutor.render import Camera
from pegtutor.scene import default_scene, obstacle_scene
from pegtutor.video import (
    ColorModel,
    fill_gaps,
    lost_runs,
    path_to_cells,
    smooth_track,
    track_frames,
    track_object,
)
from pegtutor.video_io import read_frames, tilted_camera, video_info, write_video
from pegtutor.video_plots import figure_3_1_indices

MAKE_DEMOS = Path(__file__).resolve().parents[1] / "tools" / "make_demos.py"  # in a checkout
NAMES = ("good", "poor", "occluded", "phone")
BLUE, RED, GREY = (40, 110, 220), (215, 40, 45), (230, 232, 236)


def squares(centres, size=(96, 80), side=10, other=None, seed=0, gain=None):
    """Frames of a blue square of ``side`` px at sub-pixel ``centres`` (T, 2) on noisy grey.

    The square is drawn by area coverage (anti-aliased exactly), so its centroid is the centre.
    ``other`` are the centres of a red square (a distractor); ``gain`` dims frame by frame.
    """
    rng = np.random.default_rng(seed)
    w, h = size
    u, v = np.arange(w), np.arange(h)
    frames = []
    for t, c in enumerate(np.asarray(centres, float)):
        img = np.empty((h, w, 3), float)
        img[:] = GREY
        for colour, cc in ((RED, None if other is None else other[t]), (BLUE, c)):
            if cc is None:
                continue
            cu = np.clip(
                np.minimum(u + 0.5, cc[0] + side / 2) - np.maximum(u - 0.5, cc[0] - side / 2), 0, 1
            )
            cv = np.clip(
                np.minimum(v + 0.5, cc[1] + side / 2) - np.maximum(v - 0.5, cc[1] - side / 2), 0, 1
            )
            a = (cv[:, None] * cu[None, :])[..., None]
            img = (1 - a) * img + a * np.array(colour, float)
        if gain is not None:
            img *= gain[t]
        img += rng.normal(0, 4, img.shape)
        frames.append(np.clip(np.round(img), 0, 255).astype(np.uint8))
    return np.stack(frames)


def box_around(c, side=10, margin=2):
    x0, y0 = int(np.floor(c[0] - side / 2 - margin)), int(np.floor(c[1] - side / 2 - margin))
    return (x0, y0, side + 2 * margin + 1, side + 2 * margin + 1)


# -- the shipped videos ----------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_tracking_error_on_shipped_video(name):
    truth = load_truth(ASSETS / f"demo_{name}.npz")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a short occlusion must not warn
        track = track_object(ASSETS / f"demo_{name}.mp4", truth["init_box"], progress=False)
    assert track.shape == truth["pixels"].shape
    err = np.linalg.norm(track - truth["pixels"], axis=1)
    found = np.isfinite(err)
    hidden = truth["visible"] < 0.98
    assert not np.any(~found & ~hidden), (
        f"lost frames outside the occlusion: {np.flatnonzero(~found & ~hidden)}"
    )
    assert np.mean(err[found]) <= 1.0
    assert np.max(err[found]) <= 2.0
    # never reported while the block is mostly hidden, never on the distractor
    assert not np.any(found & (truth["visible"] < 0.5))
    d = np.linalg.norm(track - truth["distractor"], axis=1)
    has = np.isfinite(d)
    assert np.all(err[has & found] < d[has & found] - 3)


def test_shipped_assets_are_small_and_match_their_truth():
    for name in NAMES:
        video = ASSETS / f"demo_{name}.mp4"
        assert video.stat().st_size < 2_000_000
        truth = load_truth(video)
        info = video_info(video)
        assert info["frames"] == len(truth["pixels"]) == len(truth["world"])
        assert (info["width"], info["height"]) == truth["camera"].size
        np.testing.assert_allclose(
            truth["camera"].world_to_pixel(truth["world"]), truth["pixels"], atol=0.05
        )
    occluded = load_truth(ASSETS / "demo_occluded.npz")["visible"]
    assert occluded.min() == 0.0 and 3 <= np.sum(occluded < 0.98) <= 10  # a short occlusion


def test_ground_truth_paths_reach_the_target_without_collisions():
    scene = default_scene()
    for name in NAMES:
        world = load_truth(ASSETS / f"demo_{name}.npz")["world"]
        np.testing.assert_allclose(world[0], scene.start_xy, atol=3e-3)
        np.testing.assert_allclose(world[-1], scene.target, atol=1e-6)
        assert not scene.block_collides(world).any()


# -- the recorder ----------------------------------------------------------------------------

SHORT = DemoRecipe(keyframes=((0.2, 0.75, 0.1), (0.35, 0.7, 0.1)), distractor=True)


def test_record_demo_is_deterministic_and_its_truth_is_consistent():
    a, b, c = record_demo(SHORT, seed=5), record_demo(SHORT, seed=5), record_demo(SHORT, seed=6)
    np.testing.assert_array_equal(a.frames, b.frames)
    assert np.abs(a.frames.astype(int) - c.frames.astype(int)).mean() > 1
    np.testing.assert_allclose(a.pixels, a.camera.world_to_pixel(a.world), atol=0.05)
    assert np.all(a.visible == 1.0)
    x, y, w, h = a.init_box
    assert x < a.pixels[0, 0] < x + w and y < a.pixels[0, 1] < y + h


def test_recorder_refuses_a_path_through_the_table():
    through = DemoRecipe(keyframes=((0.2, 0.75, 0.1), (0.3, 0.3, 0.1)))
    with pytest.raises(ValueError, match="table"):
        record_demo(through)


def test_demo_save_and_reload_round_trip(tmp_path):
    demo = record_demo(SHORT, seed=1)
    video, truth = demo.save(tmp_path / "mine")
    frames = read_frames(video)
    assert frames.shape == demo.frames.shape
    assert np.abs(frames.astype(int) - demo.frames.astype(int)).mean() < 6  # lossy codec
    back = load_truth(truth)
    np.testing.assert_array_equal(back["world"], demo.world)
    np.testing.assert_allclose(back["camera"].H, demo.camera.H)


# -- cameras ---------------------------------------------------------------------------------


def test_calibration_from_clicked_points_recovers_a_known_camera():
    scene = default_scene()
    true = tilted_camera(scene, yaw_deg=25, pitch_deg=-12, roll_deg=4, size=(640, 480))
    # points a learner can find on the table: its corners and the hole's corners
    world = np.array([[0, 0], [1, 0], [0, 0.4], [1, 0.4], [0.64, 0.2], [0.76, 0.2], [0.64, 0.4]])
    rng = np.random.default_rng(0)
    clicks = true.world_to_pixel(world) + rng.normal(0, 0.5, world.shape)  # half-pixel clicks
    cam = Camera.from_point_pairs(world, clicks, true.size)
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 11), np.linspace(0, 1, 11)), -1).reshape(-1, 2)
    assert (
        np.max(np.linalg.norm(cam.pixel_to_world(true.world_to_pixel(grid)) - grid, axis=1)) < 0.006
    )
    exact = Camera.from_point_pairs(world, true.world_to_pixel(world), true.size)
    np.testing.assert_allclose(exact.H, true.H, rtol=1e-6, atol=1e-6)


def test_tilted_camera_is_a_real_perspective_that_fits_the_image():
    scene = default_scene()
    flat = tilted_camera(scene, 0, 0, 0, size=(300, 300))
    # looking straight on: a uniform scaling and a flip, like the orthographic camera
    dx = flat.world_to_pixel(np.array([[0.1, 0.5], [0.9, 0.5]]))
    dy = flat.world_to_pixel(np.array([[0.5, 0.1], [0.5, 0.9]]))
    assert np.isclose(dx[1, 0] - dx[0, 0], dy[0, 1] - dy[1, 1]) and np.isclose(dx[0, 1], dx[1, 1])
    cam = tilted_camera(scene, yaw_deg=20, size=(320, 288))
    corners = cam.world_to_pixel(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]))
    assert np.all(corners >= 0) and np.all(corners < cam.size)
    # the near side of the table looks longer than the far side: perspective
    left = np.linalg.norm(corners[3] - corners[0])
    right = np.linalg.norm(corners[2] - corners[1])
    assert abs(left - right) / right > 0.05
    with pytest.raises(ValueError, match="yaw_deg"):
        tilted_camera(scene, yaw_deg=80)


# -- the tracker on synthetic frames ---------------------------------------------------------


def test_tracker_is_subpixel_and_ignores_a_distractor_passing_by():
    t = np.arange(30)
    centres = np.column_stack([20 + 1.7 * t, 40 + 8 * np.sin(t / 5)])
    other = np.column_stack([80 - 1.5 * t, 40 - 8 * np.sin(t / 5) + 14])  # crosses close by
    frames = squares(centres, other=other)
    track = track_frames(frames, box_around(centres[0]))
    err = np.linalg.norm(track - centres, axis=1)
    assert np.max(err) < 0.35


def test_tracker_survives_strong_dimming():
    t = np.arange(20)
    centres = np.column_stack([20 + 2.3 * t, 30 + 0.9 * t])
    frames = squares(centres, gain=np.linspace(1.0, 0.45, 20))
    track = track_frames(frames, box_around(centres[0]))
    assert np.max(np.linalg.norm(track - centres, axis=1)) < 0.4


def test_colour_model_separates_the_object_from_other_colours():
    c = np.array([[40.3, 33.6]])
    frame = squares(c, other=np.array([[70.0, 50.0]]))[0]
    model = ColorModel(frame, box_around(c[0]))
    prob = model.backproject(frame)
    assert prob[34, 40] > 0.9  # inside the blue square
    assert prob[50, 70] < 0.05  # the red one
    assert prob[5, 5] == 0.0  # grey background has no hue


def test_hidden_object_is_nan_and_long_losses_warn_with_the_frame_range(tmp_path):
    t = np.arange(40)
    centres = np.column_stack([15 + 1.5 * t, np.full(40, 35.0)])
    frames = squares(centres)
    frames[5:25] = frames[0, 0, 0]  # the square vanishes for frames 5..24
    with pytest.warns(UserWarning, match="5-24"):
        track = track_frames(frames, box_around(centres[0]))
    assert lost_runs(track) == [(5, 24)]
    err = np.linalg.norm(track - centres, axis=1)
    assert np.all(err[:5] < 0.4) and np.all(err[25:] < 0.4)  # found again after the loss
    path = write_video(tmp_path / "gone.mp4", frames, 10)
    with pytest.warns(UserWarning, match="5-24"):
        track_object(path, box_around(centres[0]))


def test_bad_inputs_raise_clear_errors(tmp_path):
    missing = tmp_path / "nothing_here.mp4"
    with pytest.raises(FileNotFoundError, match=r"nothing_here\.mp4"):
        track_object(missing, (0, 0, 5, 5))
    fake = tmp_path / "notes.mp4"
    fake.write_text("this is not a video")
    with pytest.raises(ValueError, match="not a video"):
        track_object(fake, (0, 0, 5, 5))
    video = ASSETS / "demo_good.mp4"
    for box in [(-3, 10, 20, 20), (310, 10, 20, 20), (10, 280, 20, 20), (1, 2, 3)]:
        with pytest.raises(ValueError, match="init_box"):
            track_object(video, box)
    with pytest.raises(ValueError, match="distinctive colour"):
        track_object(video, (150, 20, 15, 15))  # a box on the bare wall


def test_write_video_checks_what_it_writes(tmp_path):
    frames = squares(np.column_stack([np.linspace(20, 60, 8), np.full(8, 30.0)]), size=(64, 48))
    for ext in (".mp4", ".webm", ".avi"):
        back = read_frames(write_video(tmp_path / f"v{ext}", frames, 8))
        assert back.shape == frames.shape
        assert np.abs(back.astype(int) - frames.astype(int)).mean() < 8
    with pytest.raises(ValueError, match="even"):
        write_video(tmp_path / "odd.mp4", frames[:, :47], 8)
    with pytest.raises(TypeError, match="uint8"):
        write_video(tmp_path / "f.mp4", frames.astype(float), 8)
    with pytest.raises(ValueError, match="extension"):
        write_video(tmp_path / "v.gif", frames, 8)


# -- cleaning the track ----------------------------------------------------------------------


def test_fill_gaps_interpolates_inside_and_leaves_the_ends():
    t = np.arange(12, dtype=float)
    line = np.column_stack([2 * t + 1, -t])
    track = line.copy()
    track[[0, 4, 5, 6, 9, 11]] = np.nan
    filled = fill_gaps(track)
    np.testing.assert_allclose(filled[1:11], line[1:11])
    assert np.isnan(filled[0]).all() and np.isnan(filled[11]).all()
    short = fill_gaps(track, max_gap=2)
    assert np.isnan(short[4:7]).all() and np.allclose(short[9], line[9])


def test_smooth_track_keeps_lines_and_shrinks_noise_as_expected():
    rng = np.random.default_rng(1)
    t = np.arange(2000, dtype=float)
    line = np.column_stack([0.3 * t, 5 - 0.1 * t])
    sigma = 2.0
    noisy = line + rng.normal(0, 1, line.shape)
    smooth = smooth_track(noisy, sigma)
    np.testing.assert_allclose(smooth_track(line, sigma)[10:-10], line[10:-10], atol=1e-9)
    # a unit-variance white noise smoothed by a Gaussian of sigma frames keeps 1 / (2 sigma sqrt(pi))
    ratio = np.var((smooth - line)[20:-20]) / np.var((noisy - line)[20:-20])
    assert abs(ratio - 1 / (2 * sigma * np.sqrt(np.pi))) < 0.02
    gap = noisy.copy()
    gap[100] = np.nan
    assert np.isnan(smooth_track(gap, sigma)[100]).all()


# -- world -> cells --------------------------------------------------------------------------


def assert_guided_path(cells, scene, n):
    blocked = scene.occupancy(n)
    assert cells.dtype.kind == "i" and cells.shape[1] == 2
    np.testing.assert_array_equal(cells[0], scene.to_cell(scene.start_xy, n))
    np.testing.assert_array_equal(cells[-1], scene.to_cell(scene.target, n))
    assert np.all(np.abs(np.diff(cells, axis=0)).sum(axis=1) == 1), "not 4-connected"
    assert len({tuple(c) for c in cells}) == len(cells), "a cell is visited twice"
    assert not blocked[cells[:, 1], cells[:, 0]].any(), "the path enters solid material"


@pytest.mark.parametrize("n", [10, 20, 40, 60])
def test_cell_paths_from_the_shipped_demos(n):
    scene = default_scene()
    for name in NAMES:
        truth = load_truth(ASSETS / f"demo_{name}.npz")
        cells = path_to_cells(truth["world"], scene, n)
        assert_guided_path(cells, scene, n)


def test_cell_path_from_a_tracked_video_with_an_occlusion():
    scene = default_scene()
    truth = load_truth(ASSETS / "demo_occluded.npz")
    track = track_object(ASSETS / "demo_occluded.mp4", truth["init_box"])
    world = truth["camera"].pixel_to_world(smooth_track(fill_gaps(track), 1.0))
    assert np.max(np.linalg.norm(world - truth["world"], axis=1)) < 0.01
    assert_guided_path(path_to_cells(world, scene, 20), scene, 20)


def test_cell_path_cuts_loops_and_joins_far_points_around_walls():
    scene = default_scene()
    n = 10
    centre = lambda ix, iy: scene.cell_center(np.array([ix, iy]), n)  # noqa: E731
    # start (2, 7) -> right -> loop back through (2, 7)'s neighbour -> to the hole
    pts = np.array([centre(*c) for c in [(2, 7), (3, 7), (3, 8), (2, 8), (2, 7), (2, 6)]])
    cells = path_to_cells(pts, scene, n)
    assert_guided_path(cells, scene, n)
    np.testing.assert_array_equal(cells[:2], [[2, 7], [2, 6]])  # the loop is gone
    # a path that jumps over a wall between start and hole is routed around it
    walled = obstacle_scene()
    far = np.array([walled.start_xy, [0.8, 0.45]])
    assert_guided_path(path_to_cells(far, walled, 20), walled, 20)
    with pytest.raises(ValueError, match="no finite"):
        path_to_cells(np.full((3, 2), np.nan), scene, n)


def test_fig31_moments_are_in_order_and_mean_what_they_say():
    scene = default_scene()
    world = load_truth(ASSETS / "demo_good.npz")["world"]
    idx = figure_3_1_indices(world, scene)
    assert idx["start"] == 0 < idx["edge"] < idx["inside"] <= idx["target"] < len(world)
    half = scene.block_size / 2
    assert world[idx["edge"], 1] - half < scene.table_height <= world[idx["edge"] - 1, 1] - half
    assert np.linalg.norm(world[idx["target"]] - scene.target) < 0.01


def test_the_whole_pipeline_in_one_call_matches_the_ground_truth_path():
    scene = default_scene()
    for name in ("good", "poor"):
        truth = load_truth(ASSETS / f"demo_{name}.npz")
        from_truth = path_to_cells(truth["world"], scene, 20)
        cells = demo_cells(name, 20)
        assert_guided_path(cells, scene, 20)
        # tracking is sub-pixel, so the cell path can differ only where the block skims a cell edge
        shared = {tuple(c) for c in cells} & {tuple(c) for c in from_truth}
        assert len(shared) >= 0.8 * len(from_truth)


def test_progress_bar_on_request(capsys):
    truth = load_truth(ASSETS / "demo_good.npz")
    track_object(ASSETS / "demo_good.mp4", truth["init_box"], progress=True)
    assert "tracking" in capsys.readouterr().err
    track_object(ASSETS / "demo_good.mp4", truth["init_box"])  # short video: no bar by default
    assert "tracking" not in capsys.readouterr().err


def test_tracker_reads_the_sandbox_renderer_pictures():
    # the arm sandbox draws with SceneRenderer: a clean block and grey arm links
    from pegtutor.render import SceneRenderer

    scene = default_scene()
    renderer = SceneRenderer(scene)
    s = np.linspace(0, 1, 25)[:, None]
    world = (1 - s) * scene.start_xy + s * np.array([0.7, 0.5])
    frames = []
    for c in world:
        x, y = c
        link = np.array([[x - 0.01, y + 0.02], [x + 0.01, y + 0.02], [0.91, 0.99], [0.89, 0.99]])
        frames.append(renderer.frame(block_at=c, polygons=[link]))
    pixels = renderer.camera.world_to_pixel(world)
    box = box_around(pixels[0], side=15, margin=2)
    err = np.linalg.norm(track_frames(np.stack(frames), box) - pixels, axis=1)
    # cv2's anti-aliased polygons are themselves only ~0.25 px true to their vertices
    assert err.mean() < 0.35 and err.max() < 0.6


@pytest.mark.slow
@pytest.mark.skipif(
    not MAKE_DEMOS.is_file(), reason="tools/make_demos.py is in the repository only"
)
@pytest.mark.parametrize("name", NAMES)
def test_make_demos_regenerates_the_shipped_files(name, tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_demos", MAKE_DEMOS)
    make_demos = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_demos)
    demo = record_demo(name, seed=make_demos.SEEDS[name])
    video, truth = demo.save(tmp_path / f"demo_{name}")
    shipped = load_truth(ASSETS / f"demo_{name}.npz")
    fresh = load_truth(truth)
    # floats equal to rounding: numpy's float64 sin, cos and exp take SIMD paths on AVX-512
    # machines and the C library's elsewhere, which can differ in the last bit
    for key in ("world", "pixels", "visible", "distractor", "init_box"):
        if np.issubdtype(np.asarray(shipped[key]).dtype, np.floating):
            np.testing.assert_allclose(fresh[key], shipped[key], rtol=1e-12, atol=1e-12)
        else:
            np.testing.assert_array_equal(fresh[key], shipped[key])
    # same frames through the same codec: identical with this OpenCV build, close with any other
    diff = np.abs(read_frames(video).astype(int) - read_frames(ASSETS / f"demo_{name}.mp4"))
    assert diff.mean() < 0.5
