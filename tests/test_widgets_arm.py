"""The teleoperation panel of notebook 05, driven by clicking its buttons."""

import matplotlib
import numpy as np
import pytest

from pegtutor.demo import load_truth
from pegtutor.widgets.arm import ArmTeleop, teleop_command

matplotlib.use("Agg")


def lagged_distance(u: float, seconds: float, tau: float = 0.1) -> float:
    """Distance covered from rest by a first-order velocity response to the command ``u``."""
    return u * (seconds - tau * (1 - np.exp(-seconds / tau)))


def test_right_button_moves_the_block_right_by_the_expected_distance():
    panel = ArmTeleop()
    start = panel.env.state[:2].copy()
    before = panel.state_line.value
    draws = panel.n_draws
    panel.pad["right"].click()
    moved = panel.env.state[:2] - start
    # 3 steps of 0.1 s at 0.2 m/s, from rest, through the 0.1 s lag (discrete: within 3 mm)
    assert moved[0] == pytest.approx(lagged_distance(0.2, 0.3), abs=0.003)
    assert abs(moved[1]) < 0.002
    assert panel.state_line.value != before and panel.n_draws == draws + 1
    assert f"({panel.env.state[0]:.3f}" in panel.state_line.value


def test_buttons_carry_the_css_classes_of_the_browser_test():
    panel = ArmTeleop()
    for name, button in panel.pad.items():
        assert f"pegtutor-teleop-{name}" in button._dom_classes
    assert "pegtutor-teleop-state" in panel.state_line._dom_classes
    assert panel.state_line in panel.widget.children


def test_pressing_down_reports_the_table_contact_and_reset_returns_to_start():
    panel = ArmTeleop()
    panel.speed.value = 0.3
    panel.steps.value = 10
    for _ in range(2):
        panel.press("down")
    assert panel.env.state[1] == pytest.approx(0.4 + 0.025, abs=0.003)
    assert "table left" in panel.state_line.value
    panel.reset_button.click()
    np.testing.assert_allclose(panel.env.state[:2], panel.env.scene.start_xy, atol=1e-9)


def test_record_toggle_saves_video_and_truth(tmp_path):
    panel = ArmTeleop(record_path=tmp_path / "teleop.mp4")
    panel.record.value = True
    panel.press("right")
    panel.press("down")
    panel.record.value = False
    video, npz = panel.saved
    assert video.is_file() and npz.is_file()
    truth = load_truth(npz)
    assert len(truth["world"]) == 1 + 2 * panel.steps.value
    np.testing.assert_allclose(truth["world"][-1], panel.env.state[:2])
    assert "Saved 7 frames" in panel.label.value


def test_scene_choice_builds_the_wall_scene():
    panel = ArmTeleop()
    panel.scene_choice.value = "wall"
    assert len(panel.env.scene.walls) == 1


def test_bad_direction_raises():
    with pytest.raises(ValueError, match="direction"):
        teleop_command("north", 0.1)
    np.testing.assert_allclose(teleop_command("up", 0.2), [0.0, 0.2])
