"""The panels of notebook 04: callbacks driven by setting .value and calling .click()."""

import numpy as np
import pytest

from pegtutor.guidance import path_steps
from pegtutor.widgets.guidance import (
    DrawPathPanel,
    GuidedFieldPanel,
    format_waypoints,
    parse_waypoints,
)


def test_parse_and_format_waypoints():
    assert parse_waypoints("4,15; 8,14") == [(4, 15), (8, 14)]
    assert parse_waypoints("(4, 15) (8, 14)") == [(4, 15), (8, 14)]
    assert parse_waypoints(format_waypoints([(1, 2), (3, 4)])) == [(1, 2), (3, 4)]
    for bad in ("4,15; 8", "a,b", "", "1.5,2"):
        with pytest.raises(ValueError):
            parse_waypoints(bad)


def test_draw_path_panel_buttons_edit_the_demo():
    panel = DrawPathPanel(size=10, n_episodes=20)
    env = panel.env
    start = env.cell_of(env.start_state)
    draws = panel.n_draws
    panel.ix.value, panel.iy.value = 0, start[1]
    panel.add.click()
    assert panel.waypoints()[-1] == (0, start[1])
    assert tuple(panel.path[-1]) == env.cell_of(env.goal_state)
    assert (0, start[1]) in map(tuple, panel.path)
    assert panel.n_draws > draws and panel.message == ""
    n_before = len(panel.waypoints())
    panel.undo.click()
    assert len(panel.waypoints()) == n_before - 1
    panel.clear.click()
    assert panel.waypoints() == [start]
    # only the start: the path is a shortest one, and Phi's steps to go equal it
    assert len(panel.path) - 1 == env.optimal_length
    assert path_steps(env, panel.path)[env.start_state] == env.optimal_length


def test_draw_path_panel_reports_impossible_waypoints():
    panel = DrawPathPanel(size=10, n_episodes=20)
    good = panel.path.copy()
    blocked = tuple(int(v) for v in np.argwhere(panel.env.blocked)[0][::-1])
    panel.text.value = format_waypoints([blocked])
    assert "blocked" in panel.message
    assert np.array_equal(panel.path, good)  # the last good drawing is kept
    panel.text.value = "what?"
    assert "waypoints" in panel.message


def test_guided_field_panel_switches_demo_field_and_size():
    panel = GuidedFieldPanel(demo="poor", field="potential", size=10)
    assert panel.message == ""
    (poor,) = panel.paths()
    panel.demo.value = "good"
    (good,) = panel.paths()
    assert len(good) < len(poor)  # the good demo is the shorter one
    panel.demo.value = "good + poor"
    assert len(panel.paths()) == 2
    draws = panel.n_draws
    panel.field.value = "naive"
    panel.size.value = 20
    assert panel.n_draws == draws + 2 and panel.env.size == 20
    assert "does not reach" in panel.figure.axes[0].get_title()  # naive bumps: no direction
    panel.field.value = "model"
    assert "steps (shortest" in panel.figure.axes[0].get_title()
