"""The scene: geometry answers checked against hand-computed values, and impossible scenes."""

import numpy as np
import pytest

from pegtutor.scene import Rect, Scene, default_scene, draw_scene, obstacle_scene


def test_default_geometry_by_hand():
    s = default_scene()
    # the target rests on the hole floor: 0.4 - 0.2 + 0.05 / 2
    np.testing.assert_allclose(s.target, [0.7, 0.225])
    assert s.hole.x0 == pytest.approx(0.64) and s.hole.x1 == pytest.approx(0.76)
    points = np.array(
        [
            [0.2, 0.39],  # in the table
            [0.7, 0.3],  # in the hole
            [0.7, 0.19],  # below the hole floor
            [0.5, 0.6],  # free air
            [-0.01, 0.6],  # left of the workspace
            [0.63, 0.35],  # table just left of the hole
        ]
    )
    np.testing.assert_array_equal(s.is_solid(points), [True, False, True, False, True, True])
    np.testing.assert_array_equal(s.in_hole(points), [False, True, False, False, False, False])


def test_block_collision_and_clearance():
    s = default_scene()
    half = s.block_size / 2
    # resting on the table top touches but does not overlap; 1 mm lower overlaps
    assert not s.block_collides(np.array([0.3, 0.4 + half]))
    assert s.block_collides(np.array([0.3, 0.4 + half - 1e-3]))
    assert s.touching(np.array([0.3, 0.4 + half])) == ["table left"]
    # 10 cm above the table, far from the walls: clearance 0.1
    assert s.block_clearance(np.array([0.3, 0.5 + half])) == pytest.approx(0.1)
    # against the hole's left side wall
    x = s.hole.x0 + half
    assert "table left" in s.touching(np.array([x, 0.3]))
    assert s.block_in_hole(s.target)
    assert not s.block_in_hole(np.array([0.7, 0.4]))  # straddling the surface


def test_occupancy_matches_point_tests_and_keeps_hole_open():
    s = obstacle_scene()
    for n in (10, 15, 20, 30, 40, 60):
        blocked = s.occupancy(n)
        assert blocked.shape == (n, n)
        iy, ix = np.nonzero(~blocked)
        centres = s.cell_center(np.stack([ix, iy], axis=-1), n)
        assert not s.is_solid(centres).any()
        tx, ty = s.to_cell(s.target, n)
        assert not blocked[ty, tx]
        # the wall between start and hole blocks at least one cell on grids fine enough
        if n >= 20:
            wx, wy = s.to_cell(np.array([0.45, 0.5]), n)
            assert blocked[wy, wx]


def test_to_cell_and_cell_center_are_inverse():
    s = default_scene()
    cells = np.array([[0, 0], [3, 7], [19, 19]])
    np.testing.assert_array_equal(s.to_cell(s.cell_center(cells, 20), 20), cells)
    np.testing.assert_array_equal(s.to_cell(np.array([1.0, 1.0]), 20), [19, 19])


def test_wall_blocks_a_path_that_is_clear_without_it():
    # level flight at y = 0.5 from the start's x to above the hole
    line = np.stack([np.linspace(0.2, 0.7, 200), np.full(200, 0.5)], axis=-1)
    assert not default_scene().block_collides(line).any()
    assert obstacle_scene().block_collides(line).any()
    # the straight line from start to target clips the table's edge beside the hole:
    # the block has to go over and then down, even without a wall
    straight = np.linspace(default_scene().start_xy, default_scene().target, 400)
    assert default_scene().block_collides(straight).any()


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"hole_width": 1.5}, "wider than the table"),
        ({"block_size": 0.15}, "larger than the hole"),
        ({"start": (0.2, 0.3)}, "inside solid material"),
        ({"hole_x": 0.97}, "leaves the table"),
        ({"hole_depth": 0.5}, "deeper than the table"),
        ({"table_height": 1.2}, "inside the workspace"),
        ({"width": float("nan")}, "finite"),
        ({"start": (0.44, 0.5), "walls": (Rect(0.4, 0.4, 0.5, 0.6, "wall", "w"),)}, "inside solid"),
    ],
)
def test_impossible_scenes_are_rejected(changes, message):
    with pytest.raises(ValueError, match=message):
        default_scene().replace(**changes)


def test_bad_rects_and_points():
    with pytest.raises(ValueError, match="x0 < x1"):
        Rect(0.5, 0.0, 0.4, 1.0)
    with pytest.raises(ValueError, match="kind"):
        Rect(0.0, 0.0, 1.0, 1.0, kind="lava")
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        default_scene().is_solid(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        default_scene().is_solid(np.array([np.nan, 0.5]))
    with pytest.raises(ValueError, match="too coarse"):
        Scene(hole_width=0.06, hole_x=0.76).occupancy(5)


def test_draw_scene_draws_every_solid():
    import matplotlib

    matplotlib.use("Agg")
    s = obstacle_scene()
    ax = draw_scene(s)
    # one patch per solid, plus the block
    assert len(ax.patches) == len(s.solids()) + 1


def test_grid_lines_fall_on_cell_boundaries():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pegtutor.scene import draw_grid_lines

    _, ax = plt.subplots()
    draw_grid_lines(ax, default_scene(), 4)
    xs = sorted(
        line.get_xdata()[0] for line in ax.lines if line.get_xdata()[0] == line.get_xdata()[1]
    )
    assert xs == pytest.approx([0.0, 0.25, 0.5, 0.75, 1.0])
    assert len(ax.lines) == 10
    plt.close("all")
