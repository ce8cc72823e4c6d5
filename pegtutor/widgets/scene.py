"""``SceneExplorer``: move the hole and a wall with sliders and watch the scene redraw.

Used in ``00_welcome.ipynb``.
"""

from __future__ import annotations

import ipywidgets as W
import matplotlib.pyplot as plt

from pegtutor.scene import Scene, default_scene, draw_scene
from pegtutor.widgets.base import FigurePanel


def scene_from_controls(
    base: Scene, hole_x: float, hole_width: float, wall: bool, wall_x: float
) -> Scene:
    """The scene the explorer's controls describe (raises ValueError if it is impossible)."""
    scene = base.replace(hole_x=hole_x, hole_width=hole_width)
    return scene.with_obstacle(x=wall_x) if wall else scene


class SceneExplorer(FigurePanel):
    """Sliders for the hole's position and width, a wall on/off and its position, a grid size."""

    def __init__(self, base: Scene | None = None):
        self.base = base or default_scene()
        b = self.base
        self.hole_x = W.FloatSlider(
            value=b.hole_x, min=0.15, max=0.9, step=0.01, description="hole x (m)"
        )
        self.hole_width = W.FloatSlider(
            value=b.hole_width, min=0.02, max=0.3, step=0.01, description="hole width"
        )
        self.wall = W.Checkbox(value=False, description="wall on the table")
        self.wall_x = W.FloatSlider(
            value=0.45, min=0.05, max=0.95, step=0.01, description="wall x (m)"
        )
        self.grid = W.Dropdown(
            options=[("no grid", 0), ("10 x 10", 10), ("20 x 20", 20), ("40 x 40", 40)],
            value=0,
            description="grid",
        )
        self.scene = self.base
        super().__init__([self.hole_x, self.hole_width, self.wall, self.wall_x, self.grid])

    def draw(self):
        self.scene = scene_from_controls(
            self.base, self.hole_x.value, self.hole_width.value, self.wall.value, self.wall_x.value
        )
        fig, ax = plt.subplots(figsize=(5, 5))
        draw_scene(self.scene, ax=ax, grid=self.grid.value or None, title="the scene")
        return fig
