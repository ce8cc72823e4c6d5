"""The continuous world of the course: a simulated arm carries the block into the hole.

This is the sandbox of section 3-3 of the source.  A three-link arm (geometry, kinematics and
the low-level controller are in :mod:`pegtutor.arm_control`) holds the block in its gripper;
the block is attached, not grasped, and is kept level.  The physics (pymunk 7: the scene's
solids, joint motors with torque limits, fixed substeps, so the same start and commands give
the same trajectory) is :class:`~pegtutor.arm_sim.ArmSim` of :mod:`pegtutor.arm_sim`,
re-exported here; each control period lasts ``dt`` seconds (default 0.1 s).

**The command** ``u = (u_x, u_y)`` is a velocity set-point for the block's centre in m/s,
held for one control period; each component lies in ``[-u_max, u_max]`` (default 0.3 m/s, at
most ``U_MAX_LIMIT`` = 0.4 m/s: faster, the block sinks further into what it hits).
The block's velocity follows it with a first-order lag (time constant 0.1 s), as far as the
torque limits and contacts allow.  Components that would push the wrist out of the arm's
reach (within ``REACH_MARGIN`` of the elbow's limits) are dropped, as pushes into a wall are.

**The state** the learner sees is ``x = (x_c, y_c, x'_c, y'_c)``: the block centre's position
(m) and velocity (m/s) -- never the joint angles (the source's second assumption).

:class:`PegArmEnv` wraps the simulation as a Gymnasium environment; :func:`collect_transitions`
gathers the ``(x_t, u_t, x_{t+1})`` data that the Gaussian process of notebook 06 learns from.

Taught in ``05_arm_sandbox.ipynb``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import gymnasium as gym
import numpy as np

from pegtutor import validation as check

if TYPE_CHECKING:
    from matplotlib.axes import Axes

from pegtutor.arm_control import (
    ArmGeometry,
    TaskSpaceController,
)
from pegtutor.arm_sim import (
    FREE_SPACE_TOL,
    U_MAX_LIMIT,
    ArmSim,
    StepContacts,
    random_command_excursion,
)
from pegtutor.costs import SaturatingCost
from pegtutor.demo import demo_camera
from pegtutor.render import Camera, SceneRenderer
from pegtutor.scene import COLORS, Scene, default_scene
from pegtutor.storage import write_csv, write_npz

__all__ = [
    "FREE_SPACE_TOL",
    "U_MAX_LIMIT",
    "ArmSim",
    "Episode",
    "PegArmEnv",
    "Recorder",
    "StepContacts",
    "Transitions",
    "arm_polygons",
    "collect_transitions",
    "draw_arm",
    "plot_episode",
    "plot_transitions",
    "plot_velocity_response",
    "random_command_excursion",
    "run_episode",
]

# The physics (ArmSim, StepContacts and the simulation's limits) lives in pegtutor.arm_sim and
# is re-exported here.


# -- pictures -----------------------------------------------------------------------------


def arm_polygons(points: np.ndarray, geometry: ArmGeometry, block_size: float) -> list[np.ndarray]:
    """World polygons of the arm's links for joint positions ``points (4, 2)``.

    Returns a list of (4, 2) rectangles: the mount, the upper arm, the forearm and the hand
    (which stops at the top of the block).
    """
    p = np.asarray(points, dtype=float)
    out = []
    m = 0.03
    base = p[0]
    out.append(base + np.array([[-m, -m], [m, -m], [m, m], [-m, m]]))
    hand_end = p[3] + (p[2] - p[3]) * (block_size / 2) / np.linalg.norm(p[2] - p[3])
    ends = [(p[0], p[1]), (p[1], p[2]), (p[2], hand_end)]
    for (a, b), w in zip(ends, geometry.widths, strict=True):
        d = b - a
        n = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-12) * (w / 2)
        out.append(np.array([a - n, b - n, b + n, a + n]))
    return out


def draw_arm(
    sim: ArmSim, ax: Axes | None = None, trail: np.ndarray | None = None, title: str | None = None
) -> Axes:
    """Draw the scene, the arm and the block with matplotlib; return the axes.

    ``trail`` (k, 2) draws a path of the block's centre (say, the episode so far).
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from pegtutor.scene import draw_scene

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    draw_scene(sim.scene, ax=ax, block_at=sim.block_xy, title=title)
    colour = tuple(c / 255 for c in COLORS["arm"])
    polys = arm_polygons(sim.joint_positions(), sim.geometry, sim.scene.block_size)
    for i, poly in enumerate(polys):
        behind = i < 3  # mount, upper arm, forearm are behind the scene's plane
        ax.add_patch(Polygon(poly, color=colour, alpha=0.45 if behind else 0.95, zorder=2.5))
    if trail is not None and len(trail):
        t = np.asarray(trail, dtype=float)
        ax.plot(t[:, 0], t[:, 1], "-", color=tuple(c / 255 for c in COLORS["start"]), lw=1.5)
    return ax


# -- the Gymnasium environment -------------------------------------------------------------
class PegArmEnv(gym.Env):
    """Gymnasium environment: carry the block into the hole (section 3-3 of the source).

    Observation ``x = (x_c, y_c, x'_c, y'_c)`` (float32, m and m/s), plus Gaussian noise of
    standard deviation ``obs_noise`` if asked.  Action ``u (2,)``: the block's velocity
    set-point in m/s, each component in ``[-u_max, u_max]``; values outside are clipped (the
    motors saturate), a wrong shape or a NaN raises ``ValueError``.  One step lasts ``dt``.

    Reward ``-c(x)`` with the source's saturating cost ``c = 1 - exp(-d^2 / sigma_c^2)``
    (``d`` = distance of the block's centre to the target, ``sigma_c = cost_width``), the
    :class:`pegtutor.costs.SaturatingCost` kept as ``env.cost``.
    Terminated when the block rests at the target (in the hole, within ``target_tol`` of the
    target, slower than ``rest_speed``); truncated after ``horizon`` steps.

    ``info`` holds ``state`` (the true state), ``block_contacts`` and ``hand_contacts`` (names
    of the solids touched this step), ``collisions`` (contacts that began this step),
    ``n_collisions`` (so far this episode), ``impact_impulse`` (N s), ``in_hole``,
    ``at_target`` (and its alias ``success``), ``distance`` (m), ``cost``, ``action`` (the
    applied, clipped command).

    Parameters
    ----------
    scene
        The world (default scene; :func:`pegtutor.scene.obstacle_scene` adds a wall).
    horizon
        Steps per episode (default 50, i.e. 5 s).
    obs_noise
        Standard deviation of the observation noise (same units as the state).
    start_noise
        Standard deviation (m) of a Gaussian perturbation of the start position.
    render_mode
        ``None`` or ``"rgb_array"`` (:meth:`render` returns an RGB ``uint8`` frame).
    u_max, dt, substeps, cost_width, target_tol, rest_speed
        See above and :class:`ArmSim`.
    geometry, controller
        Passed on to the simulation.
    camera
        The camera of :meth:`render`; default the demo videos' camera
        (:func:`pegtutor.demo.demo_camera`, 320 x 290 pixels), so recordings look like demos.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scene: Scene | None = None,
        horizon: int = 50,
        obs_noise: float = 0.0,
        start_noise: float = 0.0,
        render_mode: str | None = None,
        u_max: float = 0.3,
        dt: float = 0.1,
        substeps: int = 10,
        cost_width: float = 0.25,
        target_tol: float = 0.02,
        rest_speed: float = 0.05,
        geometry: ArmGeometry | None = None,
        controller: TaskSpaceController | None = None,
        camera: Camera | None = None,
    ):
        super().__init__()
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        horizon = check.integer("horizon", horizon, minimum=1)
        rest_speed = check.positive("rest_speed", rest_speed)
        for name, value in (("obs_noise", obs_noise), ("start_noise", start_noise)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be >= 0, got {value}")
        dt = check.positive("dt", dt)
        substeps = check.integer("substeps", substeps, minimum=1)
        for name, value in (
            ("u_max", u_max),
            ("cost_width", cost_width),
            ("target_tol", target_tol),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")
        if u_max > U_MAX_LIMIT:
            raise ValueError(
                f"u_max must be at most {U_MAX_LIMIT} m/s (faster, the simulated block sinks "
                f"into solids); got {u_max}"
            )
        self.scene = scene or default_scene()
        self.horizon = int(horizon)
        self.obs_noise, self.start_noise = float(obs_noise), float(start_noise)
        self.render_mode = render_mode
        self.u_max, self.dt, self.substeps = float(u_max), float(dt), int(substeps)
        self.cost_width, self.target_tol = float(cost_width), float(target_tol)
        self.cost = SaturatingCost(self.scene.target, self.cost_width, dims=(0, 1))
        self.rest_speed = float(rest_speed)
        self.geometry = geometry or ArmGeometry()
        self.controller = controller or TaskSpaceController()
        self.camera = camera or demo_camera(self.scene)
        self._renderer: SceneRenderer | None = None
        s = self.scene
        vmax = 2.0
        low = np.array([-0.05, -0.05, -vmax, -vmax], dtype=np.float32)
        high = np.array([s.width + 0.05, s.height + 0.05, vmax, vmax], dtype=np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Box(-self.u_max, self.u_max, shape=(2,), dtype=np.float32)
        self.sim: ArmSim | None = None
        self.t = 0
        self.n_collisions = 0

    # -- fixed facts the learner may use -----------------------------------------------------
    @property
    def target(self) -> np.ndarray:
        """Target of the block's centre (2,): resting on the hole's floor."""
        return self.scene.target

    @property
    def start_state(self) -> np.ndarray:
        """The (unperturbed) start state ``(x_c, y_c, 0, 0)`` (4,)."""
        return np.concatenate([self.scene.start_xy, [0.0, 0.0]])

    @property
    def target_state(self) -> np.ndarray:
        """The target state ``(x_target, y_target, 0, 0)`` (4,)."""
        return np.concatenate([self.target, [0.0, 0.0]])

    @property
    def state(self) -> np.ndarray:
        """The true (noise-free) state (4,)."""
        self._need_reset()
        return self.sim.state

    def _need_reset(self) -> None:
        if self.sim is None:
            raise RuntimeError("call reset() before step(), state or render()")

    # -- the Gymnasium interface -----------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        """Start a new episode at the start (perturbed by ``start_noise``, or ``options["start"]``)."""
        super().reset(seed=seed)
        options = options or {}
        if "start" in options:
            start = np.asarray(options["start"], dtype=float)
        else:
            start = self.scene.start_xy.copy()
            if self.start_noise > 0:
                for _ in range(100):  # redraw the rare perturbation that lands in solid
                    trial = start + self.start_noise * self.np_random.standard_normal(2)
                    if not self.scene.block_collides(trial):
                        start = trial
                        break
        self.sim = ArmSim(self.scene, start, self.geometry, self.controller, self.dt, self.substeps)
        self.t = 0
        self.n_collisions = 0
        state = self.sim.state
        return self._observe(state), self._info(state, StepContacts(), np.zeros(2))

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Apply the command ``action (2,)`` (m/s) for ``dt`` seconds."""
        self._need_reset()
        u = self.check_action(action)
        contacts = self.sim.step(u)
        self.t += 1
        self.n_collisions += contacts.new_contacts
        state = self.sim.state
        info = self._info(state, contacts, u)
        terminated = bool(info["at_target"])
        truncated = self.t >= self.horizon
        return self._observe(state), -float(info["cost"]), terminated, truncated, info

    def check_action(self, action: np.ndarray) -> np.ndarray:
        """The command as a float array (2,), clipped to the action box; raise on bad input."""
        try:
            complex_ = np.iscomplexobj(action)  # numpy's float() would keep the real parts
            u = None if complex_ else np.asarray(action, dtype=float)
        except (TypeError, ValueError) as err:
            raise TypeError(f"the action must be two numbers (u_x, u_y) in m/s: {err}") from None
        if complex_:
            raise ValueError(f"the action must be real (u_x, u_y) in m/s, got {action!r}")
        if u.shape != (2,):
            raise ValueError(f"the action must have shape (2,) = (u_x, u_y) in m/s, got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError(f"the action must be finite, got {u.tolist()}")
        return np.clip(u, -self.u_max, self.u_max)

    def _observe(self, state: np.ndarray) -> np.ndarray:
        obs = state
        if self.obs_noise > 0:
            obs = state + self.obs_noise * self.np_random.standard_normal(4)
        s = self.observation_space
        return np.clip(obs, s.low, s.high).astype(np.float32)

    def _info(self, state: np.ndarray, contacts: StepContacts, u: np.ndarray) -> dict:
        xy = state[:2]
        distance = float(np.linalg.norm(xy - self.target))
        in_hole = bool(self.scene.block_in_hole(xy))
        speed = float(np.linalg.norm(state[2:]))
        at_target = in_hole and distance <= self.target_tol and speed <= self.rest_speed
        return {
            "state": state.copy(),
            "block_contacts": list(contacts.block),
            "hand_contacts": list(contacts.hand),
            "collisions": contacts.new_contacts,
            "n_collisions": self.n_collisions,
            "impact_impulse": contacts.impact_impulse,
            "in_hole": in_hole,
            "at_target": at_target,
            "success": at_target,
            "distance": distance,
            "cost": float(self.cost.cost(state)),
            "action": np.asarray(u, dtype=float).copy(),
        }

    def render(self) -> np.ndarray:
        """An RGB frame (height, width, 3) ``uint8`` of the scene, the arm and the block."""
        self._need_reset()
        if self._renderer is None:
            self._renderer = SceneRenderer(self.scene, self.camera)
        polys = arm_polygons(self.sim.joint_positions(), self.geometry, self.scene.block_size)
        return self._renderer.frame(self.sim.block_xy, polygons=polys)

    def frame(self) -> np.ndarray:
        """The same RGB frame as :meth:`render`, whatever the ``render_mode``."""
        return PegArmEnv.render(self)


# -- data for learning ---------------------------------------------------------------------
class Episode(NamedTuple):
    """One episode: ``observations`` (k+1, 4) from the reset on, ``actions`` (k, 2) as applied,
    ``rewards`` (k,), and the ``infos`` of the k steps (contacts, collisions, in-hole, ...)."""

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    infos: list[dict]


def run_episode(
    env: gym.Env,
    policy: Callable[[np.ndarray], np.ndarray] | None = None,
    seed: int | None = None,
    max_steps: int | None = None,
    rng: np.random.Generator | None = None,
) -> Episode:
    """Run one episode of ``policy`` (``policy(obs) -> u``) from ``env.reset(seed=seed)``.

    ``policy=None`` draws each command uniformly from the action box with ``rng`` (default
    ``numpy.random.default_rng(seed)``).  A policy with a ``reset()`` method is reset first.
    The episode ends when the environment terminates or truncates, or after ``max_steps``.
    """
    box = env.action_space
    if max_steps is not None:
        max_steps = check.integer("max_steps", max_steps, minimum=1)
    rng = rng if rng is not None else np.random.default_rng(check.seed("seed", seed))
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    observations, actions, rewards, infos = [np.asarray(obs, dtype=float)], [], [], []
    while max_steps is None or len(actions) < max_steps:
        if policy is None:
            u = rng.uniform(box.low, box.high)
        else:
            u = np.asarray(policy(observations[-1]), dtype=float)
        u = np.clip(u, box.low, box.high)
        obs, reward, terminated, truncated, info = env.step(u)
        observations.append(np.asarray(obs, dtype=float))
        actions.append(u)
        rewards.append(float(reward))
        infos.append(info)
        if terminated or truncated:
            break
    return Episode(
        np.array(observations), np.array(actions).reshape(-1, 2), np.array(rewards), infos
    )


class Transitions(NamedTuple):
    """Transition data ``(x_t, u_t, x_{t+1})`` for learning the dynamics (notebook 06).

    ``X`` (n, 4) states, ``U`` (n, 2) applied commands, ``X_next`` (n, 4) next states,
    ``episode`` (n,) the episode each transition came from.  ``deltas`` = ``X_next - X``
    are the GP's training targets (the source's Delta_t).
    """

    X: np.ndarray
    U: np.ndarray
    X_next: np.ndarray
    episode: np.ndarray

    @property
    def deltas(self) -> np.ndarray:
        """``X_next - X`` (n, 4)."""
        return self.X_next - self.X


def collect_transitions(
    env: gym.Env,
    policy: Callable[[np.ndarray], np.ndarray] | None = None,
    n_episodes: int = 1,
    seed: int | None = None,
    max_steps: int | None = None,
) -> Transitions:
    """Run ``n_episodes`` episodes and return every transition.

    Parameters
    ----------
    env
        Any Gymnasium environment with ``Box`` observations and actions (e.g. :class:`PegArmEnv`).
    policy
        ``policy(obs) -> u``; ``None`` draws each command uniformly from the action box
        (random exploration).  A policy with a ``reset()`` method is reset every episode.
    n_episodes
        Number of episodes; episode ``k`` is reset with seed ``seed + k``.
    seed
        Makes the start perturbations, observation noise and random commands reproducible.
    max_steps
        Stop an episode after this many steps (default: when the environment ends it).

    Returns
    -------
    Transitions
        ``X`` (n, 4), ``U`` (n, 2) (the commands as applied, after clipping to the box),
        ``X_next`` (n, 4), ``episode`` (n,).  States are the observations the learner saw.
    """
    if int(n_episodes) != n_episodes or n_episodes < 1:
        raise ValueError(f"n_episodes must be a whole number >= 1, got {n_episodes}")
    rng = np.random.default_rng(seed)
    X, U, Xn, E = [], [], [], []
    for k in range(int(n_episodes)):
        ep = run_episode(env, policy, None if seed is None else seed + k, max_steps, rng)
        X.append(ep.observations[:-1])
        U.append(ep.actions)
        Xn.append(ep.observations[1:])
        E.append(np.full(len(ep.actions), k))
    return Transitions(np.concatenate(X), np.concatenate(U), np.concatenate(Xn), np.concatenate(E))


# -- figures ---------------------------------------------------------------------------------
def plot_episode(
    scene: Scene, episode: Episode, ax: Axes | None = None, title: str | None = None
) -> Axes:
    """The scene with an episode's path of the block's centre; collisions marked with x.

    Returns the axes.
    """
    import matplotlib.pyplot as plt

    from pegtutor.scene import draw_scene

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    obs = episode.observations
    draw_scene(scene, ax=ax, block_at=obs[-1, :2], title=title)
    ax.plot(obs[:, 0], obs[:, 1], ".-", color="k", lw=1, ms=3, label="block centre", zorder=5)
    hits = [k + 1 for k, info in enumerate(episode.infos) if info["collisions"]]
    if hits:
        ax.plot(*obs[hits, :2].T, "x", color="crimson", ms=10, mew=2, label="collision", zorder=6)
    ax.legend(loc="upper right", fontsize=8)
    return ax


def plot_velocity_response(
    times: np.ndarray,
    velocities: np.ndarray,
    command: np.ndarray,
    tau: float,
    ax: Axes | None = None,
) -> Axes:
    """Measured block velocities (k, 2) against the first-order response to ``command (2,)``.

    The ideal response from rest is ``v(t) = u (1 - exp(-t / tau))``.  Returns the axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    t = np.asarray(times, dtype=float)
    fine = np.linspace(0, t.max(), 200)
    for i, (name, colour) in enumerate((("x", "C0"), ("y", "C1"))):
        ax.plot(t, velocities[:, i], "o", color=colour, label=rf"measured $\dot {name}_c$")
        ax.plot(fine, command[i] * (1 - np.exp(-fine / tau)), "-", color=colour, alpha=0.6)
    ax.plot([], [], "-", color="gray", label=r"$u\,(1 - e^{-t/\tau})$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("velocity (m/s)")
    ax.legend(fontsize=8)
    return ax


def plot_transitions(
    data: Transitions, dt: float = 0.1, axes: np.ndarray | None = None
) -> np.ndarray:
    """Three views of transition data: the paths, the position change against ``u dt``, and
    the velocity change against ``u - v``, each component against its own (x blue, y
    orange; the paths in grey).  ``dt`` is the control period ``T_c``.  Returns the axes (3,)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(10.5, 3.6))
    episodes = np.unique(data.episode)
    for j, k in enumerate(episodes):  # shades of grey: colour is kept for the components
        pts = np.concatenate(
            [data.X[data.episode == k, :2], data.X_next[data.episode == k][-1:, :2]]
        )
        shade = str(0.15 + 0.55 * j / max(len(episodes) - 1, 1))
        axes[0].plot(pts[:, 0], pts[:, 1], ".-", lw=0.8, ms=2, color=shade)
    axes[0].set_aspect("equal")
    axes[0].set_title("paths of the block's centre")
    axes[0].set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    d = data.deltas
    for i, (name, colour) in enumerate((("x", "tab:blue"), ("y", "tab:orange"))):
        axes[1].plot(
            data.U[:, i] * dt, d[:, i], ".", ms=3, color=colour, label=rf"$\Delta {name}_c$"
        )
        axes[2].plot(
            data.U[:, i] - data.X[:, 2 + i],
            d[:, 2 + i],
            ".",
            ms=3,
            color=colour,
            label=rf"$\Delta \dot {name}_c$",
        )
    axes[1].set_xlabel(r"$u_x T_c$ or $u_y T_c$ (m)")
    axes[1].set_ylabel("change of position (m)")
    axes[1].set_title("position changes")
    axes[2].set_xlabel(r"$u_x - \dot x_c$ or $u_y - \dot y_c$ (m/s)")
    axes[2].set_ylabel("change of velocity (m/s)")
    axes[2].set_title("velocity changes")
    for ax in axes[1:]:
        ax.legend(fontsize=8)
    return axes


# -- recording a demonstration ---------------------------------------------------------------
class Recorder:
    """Records a sandbox run as a video plus the block's true trajectory.

    Call :meth:`add` after every step (``recorder.add(env, u)``), then :meth:`save`.  The
    video shows the same scene, colours and camera as the demo videos of notebook 03, and the
    ``.npz`` beside it has the keys of :func:`pegtutor.demo.load_truth` (``world``,
    ``pixels``, ``visible``, ``distractor``, ``H``, ``size``, ``fps``, ``init_box``), so a
    sandbox recording goes through the same tracking pipeline as a demo.  It also holds the
    time ``t`` (k,), the block's velocity ``v`` (k, 2) and the commands ``u`` (k, 2); a
    ``.csv`` with the same trajectory is written for spreadsheets.
    """

    def __init__(self, fps: float | None = None):
        self.fps = fps
        self.frames: list[np.ndarray] = []
        self.times: list[float] = []
        self.states: list[np.ndarray] = []
        self.commands: list[np.ndarray] = []
        self.camera: Camera | None = None
        self.block_size = 0.0

    def __len__(self) -> int:
        return len(self.frames)

    def add(self, env: PegArmEnv, u: np.ndarray | None = None) -> None:
        """Append the environment's current frame and true state (and the command just applied)."""
        env = env.unwrapped
        self.camera, self.block_size = env.camera, env.scene.block_size
        if self.fps is None:
            self.fps = 1.0 / env.dt
        self.frames.append(env.frame())
        self.times.append(env.t * env.dt)
        self.states.append(env.state.copy())
        self.commands.append(np.zeros(2) if u is None else np.asarray(u, dtype=float))

    def init_box(self) -> tuple[int, int, int, int]:
        """A pixel box ``(x, y, w, h)`` around the block in the first frame, for the tracker."""
        centre = self.camera.world_to_pixel(self.states[0][:2])
        side = self.block_size / self.camera.metres_per_pixel(self.states[0][:2])
        x0, y0 = np.floor(centre - side / 2).astype(int)
        return int(x0), int(y0), int(np.ceil(side)), int(np.ceil(side))

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write the video ``path`` (``.mp4``) and its truth (``.npz``, ``.csv``) beside it.

        Returns the video's and the ``.npz``'s paths.  Raises ``ValueError`` with no frames or
        a path that does not end in ``.mp4``.
        """
        from pegtutor.video import write_video

        if not self.frames:
            raise ValueError("nothing recorded: call add(env) after each step first")
        path = Path(path)
        if path.suffix.lower() != ".mp4":
            raise ValueError(f"the video must be an .mp4 file, got {path.name!r}")
        video = write_video(path, np.stack(self.frames), self.fps)
        states = np.array(self.states)
        k = len(states)
        truth = {
            "world": states[:, :2],
            "pixels": self.camera.world_to_pixel(states[:, :2]),
            "visible": np.ones(k),
            "distractor": np.full((k, 2), np.nan),
            "H": self.camera.H,
            "size": np.array(self.camera.size),
            "fps": np.array(self.fps),
            "init_box": np.array(self.init_box()),
            "t": np.array(self.times),
            "v": states[:, 2:],
            "u": np.array(self.commands),
        }
        npz = path.with_suffix(".npz")
        write_npz(npz, compressed=True, **truth)
        rows = zip(truth["t"], truth["world"], truth["v"], truth["pixels"], truth["u"], strict=True)
        write_csv(
            path.with_suffix(".csv"),
            ["t", "x", "y", "vx", "vy", "px", "py", "ux", "uy"],
            [[f"{t:.3f}", *(f"{v:.6f}" for a in arrays for v in a)] for t, *arrays in rows],
        )
        return video, npz
