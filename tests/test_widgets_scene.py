"""The scene explorer of notebook 00, driven by setting its controls."""

import matplotlib
import pytest

from pegtutor.widgets.scene import SceneExplorer

matplotlib.use("Agg")


def test_sliders_move_the_hole_and_redraw():
    panel = SceneExplorer()
    assert panel.n_draws == 1 and panel.scene.hole_x == pytest.approx(0.7)
    panel.hole_x.value = 0.5
    assert panel.scene.hole_x == pytest.approx(0.5) and panel.n_draws == 2
    ax = panel.figure.axes[0]
    hole_left = min(p.get_x() + p.get_width() for p in ax.patches if p.get_x() == 0.0)
    assert hole_left == pytest.approx(0.5 - 0.06)


def test_wall_toggle_adds_a_wall():
    panel = SceneExplorer()
    panel.wall.value = True
    assert len(panel.scene.walls) == 1
    panel.wall_x.value = 0.3
    assert panel.scene.walls[0].center[0] == pytest.approx(0.3)


def test_impossible_setting_shows_a_message_and_keeps_the_figure():
    panel = SceneExplorer()
    before = panel.figure
    panel.hole_width.value = 0.03  # narrower than the 5 cm block
    assert "larger than the hole" in panel.message
    assert "Not possible" in panel.label.value
    assert panel.figure is before
    panel.hole_width.value = 0.1
    assert panel.message == "" and panel.figure is not before
