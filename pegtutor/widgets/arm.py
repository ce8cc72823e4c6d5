"""``ArmTeleop``: drive the sandbox arm with a pad of buttons, watch it, record a demo.

Each press of a direction button holds the velocity command ``speed`` in that direction for
``steps`` control periods (0.1 s each) and redraws the arm; the state line under the pad shows
the block's position, velocity and contacts.  The record toggle films everything from the
moment it is switched on; switching it off saves the video and the true trajectory
(:class:`pegtutor.arm.Recorder`).

The direction buttons carry the CSS classes ``pegtutor-teleop-left`` (``-right``, ``-up``,
``-down``) and the state line ``pegtutor-teleop-state``, so a browser test can find them.

Used in ``05_arm_sandbox.ipynb``.
"""

from __future__ import annotations

from pathlib import Path

import ipywidgets as W
import matplotlib.pyplot as plt
import numpy as np

from pegtutor.arm import PegArmEnv, Recorder, draw_arm
from pegtutor.scene import default_scene, obstacle_scene
from pegtutor.widgets.base import FigurePanel

#: Unit vectors of the pad's directions.
DIRECTIONS: dict[str, tuple[float, float]] = {
    "left": (-1.0, 0.0),
    "right": (1.0, 0.0),
    "up": (0.0, 1.0),
    "down": (0.0, -1.0),
}
_ARROWS = {"left": "\u2190 left", "right": "right \u2192", "up": "\u2191 up", "down": "\u2193 down"}


def teleop_command(direction: str, speed: float) -> np.ndarray:
    """The velocity command (2,) in m/s for a pad direction at ``speed`` m/s."""
    if direction not in DIRECTIONS:
        raise ValueError(f"direction must be one of {sorted(DIRECTIONS)}, got {direction!r}")
    if not speed >= 0:
        raise ValueError(f"speed must be >= 0 m/s, got {speed}")
    return speed * np.array(DIRECTIONS[direction])


def describe_state(env: PegArmEnv, info: dict | None = None) -> str:
    """One line for the learner: time, block position and velocity, contacts, hole."""
    x = env.state
    text = (
        f"t = {env.t * env.dt:4.1f} s | block at ({x[0]:.3f}, {x[1]:.3f}) m, "
        f"velocity ({x[2]:+.2f}, {x[3]:+.2f}) m/s | collisions {env.n_collisions}"
    )
    if info is not None:
        touching = info["block_contacts"] + [f"hand: {n}" for n in info["hand_contacts"]]
        text += f" | touching: {', '.join(touching) if touching else 'nothing'}"
        if info["at_target"]:
            text += " | <b>at the target!</b>"
        elif info["in_hole"]:
            text += " | in the hole"
    return text


class ArmTeleop(FigurePanel):
    """A pad of four direction buttons, a speed and a duration per press, reset and record.

    Parameters
    ----------
    scene
        ``"default"`` or ``"wall"`` (the obstacle scene) to start with.
    record_path
        Where the record toggle saves the video (``.mp4``; the truth goes beside it).
    """

    def __init__(self, scene: str = "default", record_path: str | Path = "my_sandbox_demo.mp4"):
        self.scene_choice = W.Dropdown(
            options=[("default scene", "default"), ("with a wall", "wall")],
            value=scene,
            description="scene",
        )
        self.speed = W.FloatSlider(
            value=0.2, min=0.05, max=0.3, step=0.05, description="speed (m/s)"
        )
        self.steps = W.IntSlider(value=3, min=1, max=10, description="steps/press")
        self.pad = {}
        for name in DIRECTIONS:
            button = W.Button(description=_ARROWS[name], layout=W.Layout(width="90px"))
            button.add_class(f"pegtutor-teleop-{name}")
            button.on_click(lambda _b, name=name: self.press(name))
            self.pad[name] = button
        self.reset_button = W.Button(description="reset", icon="undo")
        self.reset_button.on_click(lambda _b: self.reset())
        self.record = W.ToggleButton(value=False, description="record", icon="circle")
        self.record.observe(self._on_record, names="value")
        self.record_path = W.Text(value=str(record_path), description="save to")
        self.state_line = W.HTML()
        self.state_line.add_class("pegtutor-teleop-state")
        self.recorder: Recorder | None = None
        self.saved: tuple[Path, Path] | None = None
        self.trail: list[np.ndarray] = []
        self.info: dict | None = None
        self._new_env()
        super().__init__([self.scene_choice, self.speed, self.steps])
        # a cross-shaped pad, reset and record beside it, then the state line under it
        gap = W.Box(layout=W.Layout(width="94px"))
        cross = W.VBox(
            [
                W.HBox([gap, self.pad["up"], gap]),
                W.HBox([self.pad["left"], self.pad["down"], self.pad["right"]]),
            ]
        )
        side = W.VBox([self.reset_button, self.record, self.record_path])
        self.widget.children = (
            *self.widget.children[:-2],
            W.HBox([cross, side]),
            self.state_line,
            *self.widget.children[-2:],
        )

    # -- the simulation --------------------------------------------------------------------
    def _new_env(self) -> None:
        scene = obstacle_scene() if self.scene_choice.value == "wall" else default_scene()
        self.env = PegArmEnv(scene, horizon=10_000)
        self.env.reset(seed=0)
        self.trail = [self.env.state[:2].copy()]
        self.info = None
        self.state_line.value = describe_state(self.env)

    def press(self, direction: str) -> None:
        """Drive the block in ``direction`` for ``steps`` control periods, then redraw."""
        u = teleop_command(direction, self.speed.value)
        for _ in range(self.steps.value):
            _, _, _, _, self.info = self.env.step(u)
            self.trail.append(self.env.state[:2].copy())
            if self.recorder is not None:
                self.recorder.add(self.env, u)
        self.state_line.value = describe_state(self.env, self.info)
        self.redraw()

    def reset(self) -> None:
        """Back to the start (a recording in progress goes on from there)."""
        self._new_env()
        if self.recorder is not None:
            self.recorder.add(self.env)
        self.redraw()

    def _on_record(self, change) -> None:
        if change["new"]:
            self.recorder = Recorder()
            self.recorder.add(self.env)
            self.saved = None
            self.record.description = "stop and save"
        else:
            self.save_recording()
            self.record.description = "record"

    def save_recording(self) -> tuple[Path, Path] | None:
        """Save what was recorded (video and truth); return their paths."""
        rec, self.recorder = self.recorder, None
        if rec is None or len(rec) < 2:
            self.label.value = "Nothing recorded yet: switch record on, then drive the block."
            return None
        self.saved = rec.save(self.record_path.value)
        self.label.value = f"Saved {len(rec)} frames: <code>{self.saved[0]}</code> and <code>{self.saved[1]}</code>"
        return self.saved

    # -- drawing -----------------------------------------------------------------------------
    def draw(self):
        if self.env.scene != (
            obstacle_scene() if self.scene_choice.value == "wall" else default_scene()
        ):
            self._new_env()
        fig, ax = plt.subplots(figsize=(4.6, 4.6))
        draw_arm(self.env.sim, ax=ax, trail=np.array(self.trail), title="the arm sandbox")
        fig.tight_layout()
        return fig
