"""``PuckEnv``: the block as a puck sliding on a plane -- the smallest continuous test system.

No arm, no table, no walls: a puck of mass ``mass`` slides on a plane with viscous friction
``damping`` and is pushed by a force ``u in R^2`` (newtons), bounded by ``u_max`` per axis.
Its state is the same as the arm's, ``x = (x_c, y_c, xdot_c, ydot_c)`` (metres, m/s), so PILCO
can be developed and tested on it in seconds before it meets the pymunk sandbox.

Dynamics, with the force held constant over each control period ``dt`` and integrated with
``substeps`` semi-implicit Euler steps of ``h = dt / substeps``::

    v <- v + h (u - damping * v) / mass
    p <- p + h v

then a small Gaussian disturbance of standard deviation ``noise_std`` (m/s) is added to the
velocity, drawn from ``self.np_random``.  The terminal speed under a force ``u`` is
``u / damping`` and the velocity settles with time constant ``mass / damping``.

The start is fixed (default: the scene's start) and the target is the scene's target (the
floor of the hole, though here nothing is in the way).  The reward is minus the source's
saturating cost ``1 - exp(-d^2 / sigma^2)`` with ``sigma = reward_width``; PILCO uses its own
cost, the reward is there for other learners.  An episode is truncated after ``max_steps``.

Taught in ``08_pilco.ipynb``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pegtutor import validation as check
from pegtutor.scene import default_scene

__all__ = ["PitEnv", "PuckEnv"]


class PuckEnv(gym.Env):
    """A puck on a plane, pushed by a bounded force (see the module docstring).

    Parameters
    ----------
    start, target
        Fixed start and target positions (m); default the default scene's start and target.
    dt
        Control period (s).
    mass, damping
        Mass (kg) and viscous friction (N s/m).
    u_max
        Bound of each force component (N).
    noise_std
        Standard deviation of the velocity disturbance added every step (m/s).
    max_steps
        Episode length.
    success_radius
        ``info["success"]`` is True when the puck is this close to the target (m).
    reward_width
        ``sigma`` of the reward's saturating cost (m).
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        start: tuple[float, float] | None = None,
        target: tuple[float, float] | None = None,
        dt: float = 0.1,
        mass: float = 0.5,
        damping: float = 1.0,
        u_max: float = 1.0,
        noise_std: float = 0.002,
        max_steps: int = 40,
        substeps: int = 10,
        success_radius: float = 0.05,
        reward_width: float = 0.25,
        render_mode: str | None = None,
    ):
        scene = default_scene()
        self.start = np.array(scene.start if start is None else start, dtype=float)
        self.target = np.array(scene.target if target is None else target, dtype=float)
        for name, v in (("start", self.start), ("target", self.target)):
            if v.shape != (2,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be a finite (x, y) pair, got {v}")
        for name, v in (("dt", dt), ("mass", mass), ("damping", damping), ("u_max", u_max)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v}")
        noise_std = check.nonnegative("noise_std", noise_std)
        max_steps = check.integer("max_steps", max_steps, minimum=1)
        substeps = check.integer("substeps", substeps, minimum=1)
        success_radius = check.positive("success_radius", success_radius)
        reward_width = check.positive("reward_width", reward_width)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.dt, self.mass, self.damping, self.u_max = (
            float(dt),
            float(mass),
            float(damping),
            float(u_max),
        )
        self.noise_std, self.max_steps, self.substeps = (
            float(noise_std),
            int(max_steps),
            int(substeps),
        )
        self.success_radius, self.reward_width = float(success_radius), float(reward_width)
        self.render_mode = render_mode
        # no walls and Gaussian noise on the velocity: only the box of every float holds each
        # observation (as Gymnasium's CartPole bounds its velocities)
        big = np.finfo(np.float64).max
        self.observation_space = spaces.Box(-big, big, shape=(4,), dtype=np.float64)
        self.action_space = spaces.Box(-self.u_max, self.u_max, shape=(2,), dtype=np.float64)
        self.state = np.concatenate([self.start, np.zeros(2)])
        self.steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """Put the puck at rest at the start (the start is fixed: no randomness here)."""
        super().reset(seed=seed)
        self.state = np.concatenate([self.start, np.zeros(2)])
        self.steps = 0
        return self.state.copy(), self._info()

    def dynamics(self, state: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The noise-free next state from ``state`` (4,) under force ``u`` (2,), clipped."""
        p, v = np.array(state[:2], dtype=float), np.array(state[2:], dtype=float)
        u = np.clip(np.asarray(u, dtype=float), -self.u_max, self.u_max)
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            v = v + h * (u - self.damping * v) / self.mass
            p = p + h * v
        return np.concatenate([p, v])

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Push with the force ``action`` (2,) in N for one control period (Gymnasium's ``step``).

        Returns
        -------
        observation : ndarray, shape (4,)
            The next state (position, velocity); the velocity carries ``noise_std``.
        reward : float
            Minus the saturating cost ``1 - exp(-d^2 / reward_width^2)`` of the distance ``d``
            to the target.
        terminated : bool
            Always False: the task has no end state.
        truncated : bool
            True after ``max_steps`` steps.
        info : dict
            ``distance`` (m), ``success`` (within ``success_radius``) and ``collisions`` (0).

        Raises
        ------
        ValueError
            If ``action`` is not a finite force of shape (2,).
        """
        action = np.asarray(action, dtype=float)
        if action.shape != (2,) or not np.all(np.isfinite(action)):
            raise ValueError(f"action must be a finite force (2,), got {action}")
        nxt = self.dynamics(self.state, action)
        nxt[2:] += self.noise_std * self.np_random.standard_normal(2)
        self.state = nxt
        self.steps += 1
        info = self._info()
        reward = -(1.0 - np.exp(-(info["distance"] ** 2) / self.reward_width**2))
        truncated = self.steps >= self.max_steps
        return self.state.copy(), float(reward), False, truncated, info

    def _info(self) -> dict:
        d = float(np.linalg.norm(self.state[:2] - self.target))
        return {"distance": d, "success": d <= self.success_radius, "collisions": 0}

    def render(self) -> np.ndarray | None:
        """An RGB picture (200 x 200) of the plane: target in green, puck in blue."""
        if self.render_mode != "rgb_array":
            return None
        img = np.full((200, 200, 3), 240, dtype=np.uint8)

        def to_px(p):
            return int(np.clip(p[0] * 200, 0, 199)), int(np.clip(199 - p[1] * 200, 0, 199))

        for (cx, cy), colour, r in (
            (to_px(self.target), (30, 160, 90), 6),
            (to_px(self.state[:2]), (40, 110, 220), 5),
        ):
            yy, xx = np.ogrid[:200, :200]
            img[(xx - cx) ** 2 + (yy - cy) ** 2 <= r * r] = colour
        return img


class PitEnv(gym.Env):
    """A puck on a line that starts at the bottom of a pit and must come to rest outside it.

    A task for the difference between a linear and a nonlinear policy (``08_pilco.ipynb``).
    The puck (position ``x`` in m, velocity ``v`` in m/s, state ``(x, v)``) sits in a
    Gaussian well of depth ``depth`` (J) and width ``pit_width`` (m),

        U(x) = -depth exp(-x^2 / (2 w^2)),   f(x) = -U'(x) = -depth x / w^2 exp(-x^2 / (2 w^2)),

    and is pushed by a force ``u in [-u_max, u_max]`` against viscous friction ``damping``:
    ``mass * vdot = u + f(x) - damping * v`` (semi-implicit Euler, ``substeps`` per control
    period ``dt``, then a velocity disturbance of standard deviation ``noise_std``).  The
    target is at rest at ``target`` on the flat ground to the right.

    With the defaults the pit's walls push back harder (up to 1.8 N) than the puck can push
    (1 N), and climbing out by steady pushing is impossible for *any* policy that looks at the
    position only: such a force field is conservative, so ``1/2 m v^2 + U(x) - Phi(x)``
    (``Phi' = u``) can only fall, and ``U(x) - U(0) > u_max x`` at ``x = 0.2`` m blocks the way.
    The puck has to swing: back up to the left, then run out with the momentum.  A feedback on
    the velocity that pumps energy in the pit must brake at the target -- opposite signs in two
    regions of the state space.

    ``info["success"]``: within ``success_radius`` of the target and slower than
    ``rest_speed``.  Episodes are truncated after ``max_steps``.
    """

    def __init__(
        self,
        depth: float = 0.45,
        pit_width: float = 0.15,
        target: float = 0.5,
        mass: float = 0.5,
        damping: float = 0.2,
        u_max: float = 1.0,
        dt: float = 0.1,
        substeps: int = 10,
        noise_std: float = 0.002,
        max_steps: int = 30,
        success_radius: float = 0.05,
        rest_speed: float = 0.1,
    ):
        for name, v in (
            ("depth", depth),
            ("pit_width", pit_width),
            ("mass", mass),
            ("u_max", u_max),
            ("dt", dt),
            ("success_radius", success_radius),
            ("rest_speed", rest_speed),
        ):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v}")
        damping = check.nonnegative("damping", damping)
        noise_std = check.nonnegative("noise_std", noise_std)
        substeps = check.integer("substeps", substeps, minimum=1)
        max_steps = check.integer("max_steps", max_steps, minimum=1)
        if not np.isfinite(target):
            raise ValueError(f"target must be finite, got {target}")
        self.depth, self.pit_width, self.target = float(depth), float(pit_width), float(target)
        self.mass, self.damping, self.u_max = float(mass), float(damping), float(u_max)
        self.dt, self.substeps, self.noise_std = float(dt), int(substeps), float(noise_std)
        self.max_steps = int(max_steps)
        self.success_radius, self.rest_speed = float(success_radius), float(rest_speed)
        # every float, as the puck's (a shallow pit lets it run off)
        big = np.finfo(np.float64).max
        self.observation_space = spaces.Box(-big, big, shape=(2,), dtype=np.float64)
        self.action_space = spaces.Box(-self.u_max, self.u_max, shape=(1,), dtype=np.float64)
        self.state = np.zeros(2)
        self.steps = 0

    def field(self, x: np.ndarray | float) -> np.ndarray:
        """The pit's force ``f(x) = -U'(x)`` (N) at positions ``x`` (any shape)."""
        x = np.asarray(x, dtype=float)
        w2 = self.pit_width**2
        return -self.depth * x / w2 * np.exp(-(x**2) / (2 * w2))

    def potential(self, x: np.ndarray | float) -> np.ndarray:
        """``U(x)`` (J)."""
        x = np.asarray(x, dtype=float)
        return -self.depth * np.exp(-(x**2) / (2 * self.pit_width**2))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """At rest at the bottom of the pit (fixed start)."""
        super().reset(seed=seed)
        self.state = np.zeros(2)
        self.steps = 0
        return self.state.copy(), self._info()

    def dynamics(self, state: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The noise-free next state (2,) from ``state`` (2,) under force ``u`` (1,), clipped."""
        x, v = float(state[0]), float(state[1])
        u = float(np.clip(np.asarray(u, dtype=float).ravel()[0], -self.u_max, self.u_max))
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            v = v + h * (u + float(self.field(x)) - self.damping * v) / self.mass
            x = x + h * v
        return np.array([x, v])

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Push with the force ``action`` (one number, N) for one control period.

        Returns
        -------
        observation : ndarray, shape (2,)
            The next state ``(x, v)``; the velocity carries ``noise_std``.
        reward : float
            Minus the distance to the target (m).
        terminated : bool
            Always False.
        truncated : bool
            True after ``max_steps`` steps.
        info : dict
            ``distance`` (m), ``success`` (within ``success_radius`` of the target and at rest)
            and ``collisions`` (0).

        Raises
        ------
        ValueError
            If ``action`` is not one finite number.
        """
        action = np.asarray(action, dtype=float).reshape(-1)
        if action.shape != (1,) or not np.all(np.isfinite(action)):
            raise ValueError(f"action must be one finite force, got {action}")
        nxt = self.dynamics(self.state, action)
        nxt[1] += self.noise_std * self.np_random.standard_normal()
        self.state = nxt
        self.steps += 1
        info = self._info()
        return self.state.copy(), -info["distance"], False, self.steps >= self.max_steps, info

    def _info(self) -> dict:
        d = abs(float(self.state[0]) - self.target)
        rest = abs(float(self.state[1])) <= self.rest_speed
        return {"distance": d, "success": bool(d <= self.success_radius and rest), "collisions": 0}
