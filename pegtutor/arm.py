"""The continuous world of the course: a simulated arm carries the block into the hole.

This is the sandbox of section 3-3 of the source.  A three-link arm (geometry, kinematics and
the low-level controller are in :mod:`pegtutor.arm_control`) holds the block in its gripper;
the block is attached, not grasped, and is kept level.  The physics is pymunk 7:

- the table, the hole, the side walls and any walls or obstacles come from
  :meth:`pegtutor.scene.Scene.solids` (plus a ceiling at the top of the workspace that only
  the block touches, so it stays in the picture);
- the upper arm and forearm move in a plane just behind the scene and touch nothing; the
  hand and the block move in the scene's plane and collide with every solid;
- each joint has a velocity motor with a torque limit; gravity pulls on everything;
- time advances in control periods of ``dt`` seconds (default 0.1 s), each split into
  ``substeps`` fixed physics steps (default 10 of 0.01 s).  With a fixed step the simulation
  is deterministic: the same start and the same commands give the same trajectory.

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import gymnasium as gym
import numpy as np

from pegtutor import validation as check

if TYPE_CHECKING:
    from matplotlib.axes import Axes
import pymunk

from pegtutor.arm_control import (
    ArmGeometry,
    TaskSpaceController,
    forward_kinematics,
    inverse_kinematics,
)
from pegtutor.costs import SaturatingCost
from pegtutor.demo import demo_camera
from pegtutor.render import Camera, SceneRenderer
from pegtutor.scene import COLORS, Rect, Scene, default_scene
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

GRAVITY = 9.81
FRICTION = 0.3  # block and hand against the solids
CONTACT_MEMORY = 5  # substeps a hand contact is remembered after the surfaces last touched
TOUCH = 2e-4  # m: the block touches a solid when the gap is smaller than this
NEAR = 0.002  # m: a collision counts again only after the block was this far from the solid
#: m: the wanted velocity is clamped this far inside the wrist's reachable annulus (the elbow
#: limits make it ~0.057 m to ~0.799 m from the shoulder), so the arm is never asked for a
#: motion it cannot make -- at full reach that made the block chatter (up to 2.4 x the command)
REACH_MARGIN = 0.02
#: m/s: the largest ``u_max`` the simulation is trusted with.  Measured with random commands
#: held at the workspace's edges (``tests/benchmarks/bench_arm_limits.py``): the block's
#: deepest overlap with a solid grows with the speed it hits it at (about 2 mm at 0.3 m/s,
#: 3.5 mm at 0.4, 5 mm at 0.5, 7 mm at 1, 13 mm at 2), so the bound keeps it within
#: ``FREE_SPACE_TOL``.
U_MAX_LIMIT = 0.4
#: m: the block may overlap a solid by at most this much (8 % of its 5 cm side) under random
#: commands at any ``u_max <= U_MAX_LIMIT`` (tested in ``tests/test_arm.py``)
FREE_SPACE_TOL = 0.004
_STATIC, _BLOCK, _HAND = 1, 2, 3  # pymunk collision types
_CAT_SOLID, _CAT_CEILING, _CAT_ARM = 0b001, 0b010, 0b100


@dataclass
class StepContacts:
    """What touched what during one control period.

    Attributes
    ----------
    block, hand
        Names of the solids (``"table left"``, ``"wall at x=0.45"``, ...) the block / the hand
        touched at any substep, in the order first touched.  The block touches a solid when
        pymunk reports a contact or the gap between them is below ``TOUCH`` (0.2 mm).
    new_contacts
        How many collisions *began*: the block hit a solid after having been more than
        ``NEAR`` (2 mm) away from it, or the hand hit one it had not touched during the last
        ``CONTACT_MEMORY`` substeps.  Resting or sliding contact is not a new collision.
    impact_impulse
        Largest impulse (N s) of the first substep of a counted collision: how hard it hit.
    """

    block: list[str] = field(default_factory=list)
    hand: list[str] = field(default_factory=list)
    new_contacts: int = 0
    impact_impulse: float = 0.0


class ArmSim:
    """The pymunk simulation of the arm holding the block in a :class:`Scene`.

    Parameters
    ----------
    scene
        The world (default :func:`pegtutor.scene.default_scene`).
    start
        Initial block centre ``(2,)``; default ``scene.start``.  The arm starts at rest in the
        pose :func:`pegtutor.arm_control.inverse_kinematics` gives for it.
    geometry, controller
        The arm and its low-level controller (defaults of :mod:`pegtutor.arm_control`).
    dt, substeps
        Control period (s) and physics steps per period.

    Notes
    -----
    Use :meth:`step` with a command ``u (2,)``; read :attr:`state` (the learner's
    ``(x_c, y_c, x'_c, y'_c)``), :attr:`q` (joint angles) and :attr:`contacts`.
    """

    def __init__(
        self,
        scene: Scene | None = None,
        start: np.ndarray | None = None,
        geometry: ArmGeometry | None = None,
        controller: TaskSpaceController | None = None,
        dt: float = 0.1,
        substeps: int = 10,
    ):
        self.scene = scene or default_scene()
        self.geometry = geometry or ArmGeometry()
        self.controller = controller or TaskSpaceController()
        self.dt = check.positive("dt", dt)
        self.substeps = check.integer("substeps", substeps, minimum=1)
        self.h = self.dt / self.substeps
        start = self.scene.start_xy if start is None else check.array("start", start, (2,))
        if self.scene.block_collides(start):
            raise ValueError(f"the start {tuple(start)} puts the block inside solid material")
        self.space = pymunk.Space()
        self.space.gravity = (0.0, -GRAVITY)
        self.space.iterations = 30
        self.space.collision_slop = 0.0005  # metres: the default 0.1 is meant for pixels
        self._names: dict[pymunk.Shape, str] = {}
        self._add_solids()
        self._build_arm(inverse_kinematics(start, self.geometry))
        self.space.on_collision(_BLOCK, _STATIC, begin=self._begin, post_solve=self._post)
        self.space.on_collision(_HAND, _STATIC, begin=self._begin, post_solve=self._post)
        self.contacts = StepContacts()
        self._touching: dict[tuple[str, str], tuple[np.ndarray, int]] = {}
        self._boxes = [(r.name, r.x0, r.y0, r.x1, r.y1) for r in self.solids()]
        self._armed = {r.name: True for r in self.solids()}  # block apart since its last hit?
        self._fresh: set[tuple[str, str]] = set()  # collisions counted in this substep
        self._substep = 0
        self.collisions = 0  # collisions since the start
        self.time = 0.0

    # -- building ----------------------------------------------------------------------
    def solids(self) -> tuple[Rect, ...]:
        """The scene's solids plus the ceiling (which only the block touches)."""
        s = self.scene
        ceiling = Rect(-0.05, s.height, s.width + 0.05, s.height + 0.05, "wall", "ceiling")
        return (*s.solids(), ceiling)

    def _add_solids(self) -> None:
        body = self.space.static_body
        for rect in self.solids():
            corners = [
                (rect.x0, rect.y0),
                (rect.x1, rect.y0),
                (rect.x1, rect.y1),
                (rect.x0, rect.y1),
            ]
            shape = pymunk.Poly(body, corners)
            shape.friction = FRICTION
            shape.collision_type = _STATIC
            cat = _CAT_CEILING if rect.name == "ceiling" else _CAT_SOLID
            shape.filter = pymunk.ShapeFilter(categories=cat)
            self.space.add(shape)
            self._names[shape] = rect.name

    def _build_arm(self, q: np.ndarray) -> None:
        g = self.geometry
        L, W, M = g.lengths, g.widths, g.masses
        joints = forward_kinematics(q, g)
        angles = np.cumsum(q)
        self.links: list[pymunk.Body] = []
        for i in range(2):  # upper arm, forearm: behind the scene, no shapes
            moment = M[i] * (L[i] ** 2 + W[i] ** 2) / 12 + M[i] * (L[i] / 2) ** 2
            body = pymunk.Body(M[i], moment)
            body.center_of_gravity = (L[i] / 2, 0.0)
            self.links.append(body)
        # the hand: a bar from the wrist to the top of the block, and the block at its end
        hand = pymunk.Body()
        b = self.scene.block_size
        bar = pymunk.Poly(
            hand,
            [(0, -W[2] / 2), (L[2] - b / 2, -W[2] / 2), (L[2] - b / 2, W[2] / 2), (0, W[2] / 2)],
        )
        bar.mass = M[2]
        bar.collision_type = _HAND
        block = pymunk.Poly(
            hand,
            [
                (L[2] - b / 2, -b / 2),
                (L[2] + b / 2, -b / 2),
                (L[2] + b / 2, b / 2),
                (L[2] - b / 2, b / 2),
            ],
        )
        block.mass = g.block_mass
        block.collision_type = _BLOCK
        for shape, mask in ((bar, _CAT_SOLID), (block, _CAT_SOLID | _CAT_CEILING)):
            shape.friction = FRICTION
            shape.filter = pymunk.ShapeFilter(categories=_CAT_ARM, mask=mask)
        self.links.append(hand)
        self.hand, self.block_shape = hand, block
        for body, pos, angle in zip(self.links, joints[:3], angles, strict=True):
            body.angle = float(angle)  # first: pymunk turns a body about its centre of gravity
            body.position = tuple(pos)
        self.space.add(*self.links, bar, block)
        # joints: pivots at shoulder, elbow, wrist; the elbow's limit; three motors
        static = self.space.static_body
        parents = [static, self.links[0], self.links[1]]
        anchors = [tuple(g.base), (L[0], 0.0), (L[1], 0.0)]
        self.motors: list[pymunk.SimpleMotor] = []
        for parent, child, anchor, torque in zip(
            parents, self.links, anchors, g.max_torque, strict=True
        ):
            pivot = pymunk.PivotJoint(parent, child, anchor, (0.0, 0.0))
            motor = pymunk.SimpleMotor(parent, child, 0.0)
            motor.max_force = torque
            self.space.add(pivot, motor)
            self.motors.append(motor)
        lo, hi = g.elbow_limits
        self.space.add(pymunk.RotaryLimitJoint(self.links[0], self.links[1], lo, hi))

    # -- contact bookkeeping -------------------------------------------------------------
    def _pair(self, arbiter: pymunk.Arbiter) -> tuple[str, str, np.ndarray]:
        """(``"block"`` or ``"hand"``, the solid's name, unit normal from the mover into it)."""
        a, b = arbiter.shapes
        n = np.array(arbiter.normal)  # points from shape a to shape b
        if a in self._names:
            a, b, n = b, a, -n
        who = "block" if a.collision_type == _BLOCK else "hand"
        return who, self._names[b], n / max(np.linalg.norm(n), 1e-12)

    def _begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        who, name, _ = self._pair(arbiter)
        if who == "block":
            new = self._armed[name]
            self._armed[name] = False
        else:
            last = self._touching.get((who, name))
            new = last is None or self._substep - last[1] > CONTACT_MEMORY
        if new:
            self.contacts.new_contacts += 1
            self.collisions += 1
            self._fresh.add((who, name))

    def _post(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        who, name, normal = self._pair(arbiter)
        names = getattr(self.contacts, who)
        if name not in names:
            names.append(name)
        if arbiter.is_first_contact and (who, name) in self._fresh:
            impulse = float(np.hypot(*arbiter.total_impulse))
            self.contacts.impact_impulse = max(self.contacts.impact_impulse, impulse)
        self._touching[(who, name)] = (normal, self._substep)

    def _block_normals(self, p: np.ndarray) -> list[tuple[np.ndarray, float]]:
        """``(normal, gap)`` for every solid the block at ``p`` touches (gap < ``TOUCH``): the
        unit normal from the block into the solid and the gap (negative: overlap, m).

        Records those solids as touched in this period's contacts, and re-arms the collision
        counter of every solid the block is more than ``NEAR`` from.
        """
        half = self.scene.block_size / 2
        x, y = float(p[0]), float(p[1])
        normals = []
        for name, x0, y0, x1, y1 in self._boxes:
            # signed gaps along each axis (negative: the projections overlap)
            gx = max(x0 - (x + half), (x - half) - x1)
            gy = max(y0 - (y + half), (y - half) - y1)
            gap = max(gx, gy)
            if gap > NEAR:
                self._armed[name] = True
            if gap > TOUCH:
                continue
            if name not in self.contacts.block:
                self.contacts.block.append(name)
            if gx >= gy:  # beside the solid: the normal is horizontal
                normals.append((np.array([1.0 if x0 > x else -1.0, 0.0]), gap))
            else:  # above or below it
                normals.append((np.array([0.0, 1.0 if y0 > y else -1.0]), gap))
        return normals

    def _reach_normals(self) -> list[tuple[np.ndarray, float]]:
        """The edges of the wrist's reachable annulus as virtual surfaces ``(normal, gap)``.

        The wrist moves with the (level) block, so a block velocity with a component out of
        the annulus ``[d_min + REACH_MARGIN, d_max - REACH_MARGIN]`` (shoulder-to-wrist
        distance) is treated like a push into a wall: dropped, and backed out of if already
        beyond.  Inside the annulus nothing changes.
        """
        g = self.geometry
        r = np.asarray(self.hand.position) - np.asarray(g.base)
        d = float(np.hypot(*r))
        if d == 0.0:
            return []
        n = r / d
        L1, L2 = g.lengths[0], g.lengths[1]
        d_max = np.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * np.cos(g.elbow_limits[1])) - REACH_MARGIN
        d_min = np.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * np.cos(g.elbow_limits[0])) + REACH_MARGIN
        out = []
        if d >= d_max:
            out.append((n, d_max - d))
        if d <= d_min:
            out.append((-n, d - d_min))
        return out

    def _guard(self, v: np.ndarray) -> np.ndarray:
        """Drop the parts of the wanted velocity ``v (2,)`` that push into touched surfaces.

        The arm feels its contacts (as a real arm with force sensing does) and does not fight
        them: against the table the block slides along it, against a wall it stops.  The
        block's contacts come from the geometry (solids within ``TOUCH``), the hand's from the
        contacts pymunk reported in the last ``CONTACT_MEMORY`` substeps.
        """
        normals = self._block_normals(self.block_xy)
        normals += [
            (n, 0.0)
            for (who, _), (n, k) in self._touching.items()
            if who == "hand" and self._substep - k <= CONTACT_MEMORY
        ]
        normals += self._reach_normals()
        for _ in range(2):  # twice: in a corner, removing one normal can add to the other
            for n, _gap in normals:
                push = float(v @ n)
                if push > 0:
                    v = v - push * n
        slop = self.space.collision_slop
        for n, gap in normals:  # deeper than pymunk's slop: back out rather than fight it
            if gap < -slop:
                v = v + ((gap + slop) / (2 * self.h)) * n
        return v

    # -- reading the state ---------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        """Joint angles (3,) from the simulated bodies (relative angles, unwrapped)."""
        a1, a2, a3 = (body.angle for body in self.links)
        return np.array([a1, a2 - a1, a3 - a2])

    @property
    def qdot(self) -> np.ndarray:
        """Joint rates (3,) in rad/s."""
        w1, w2, w3 = (body.angular_velocity for body in self.links)
        return np.array([w1, w2 - w1, w3 - w2])

    @property
    def block_xy(self) -> np.ndarray:
        """The block's centre (2,) in metres, from the simulated hand body."""
        return np.array(self.hand.local_to_world((self.geometry.lengths[2], 0.0)))

    @property
    def block_velocity(self) -> np.ndarray:
        """The block centre's velocity (2,) in m/s."""
        return np.array(self.hand.velocity_at_local_point((self.geometry.lengths[2], 0.0)))

    @property
    def block_tilt(self) -> float:
        """The block's tilt from level (rad)."""
        tilt = self.hand.angle + np.pi / 2
        return float((tilt + np.pi) % (2 * np.pi) - np.pi)

    @property
    def state(self) -> np.ndarray:
        """The learner's state ``(x_c, y_c, x'_c, y'_c)`` (4,)."""
        return np.concatenate([self.block_xy, self.block_velocity])

    def joint_positions(self) -> np.ndarray:
        """Shoulder, elbow, wrist and block centre (4, 2) as the simulated bodies place them."""
        L = self.geometry.lengths
        return np.array(
            [
                self.links[0].position,
                self.links[1].position,
                self.hand.position,
                self.hand.local_to_world((L[2], 0.0)),
            ]
        )

    # -- advancing -------------------------------------------------------------------------
    def step(self, u: np.ndarray) -> StepContacts:
        """Hold the command ``u (2,)`` (m/s) for one control period; return its contacts."""
        u = np.asarray(u, dtype=float)
        self.contacts = StepContacts()
        plan = self.controller.velocity_plan(self.block_velocity, u, self.h, self.substeps)
        for v_wanted in plan:
            v_wanted = self._guard(v_wanted)
            rates = self.controller.joint_rates(self.q, v_wanted, self.h, self.geometry)
            for motor, rate in zip(self.motors, rates, strict=True):
                # pymunk's SimpleMotor drives  w_parent - w_child  to its rate
                motor.rate = -float(rate)
            self._fresh.clear()
            self.space.step(self.h)
            self._substep += 1
        self.time += self.dt
        return self.contacts


# -- the simulation's limits ------------------------------------------------------------------
def random_command_excursion(
    scene: Scene | None = None,
    u_max: float = 0.3,
    steps: int = 300,
    hold: int = 20,
    seed: int = 0,
) -> dict:
    """Drive the arm with random commands and measure how far the block leaves free space.

    Each command is drawn uniformly from ``[-u_max, u_max]^2`` and held for ``hold`` control
    periods (long enough to reach the workspace's edges, the ceiling and the arm's full
    reach).  After every period the block's square is compared with every solid (the
    scene's, its sides and the ceiling).

    Returns a dict: ``overlap`` (m, the deepest overlap of the block with a solid),
    ``solid`` (its name), ``crossings`` (times the block's centre passed a wall or obstacle
    sideways while below its top: tunnelling), ``speed_ratio`` (the largest block speed over
    the largest commanded speed ``sqrt(2) u_max``).  Measured in
    ``tests/benchmarks/bench_arm_limits.py`` and tested in ``tests/test_arm.py``.
    """
    scene = scene or default_scene()
    steps = check.integer("steps", steps, minimum=1)
    hold = check.integer("hold", hold, minimum=1)
    u_max = check.positive("u_max", u_max)
    rng = np.random.default_rng(check.seed("seed", seed))
    sim = ArmSim(scene)
    half = scene.block_size / 2
    boxes = [(r.name, r.x0, r.y0, r.x1, r.y1) for r in sim.solids()]
    walls = [(r.x0, r.x1, r.y1) for r in (*scene.walls, *scene.obstacles)]
    overlap, solid, crossings, speed = 0.0, "", 0, 0.0
    x_prev, y_prev = sim.block_xy
    u = np.zeros(2)
    for t in range(steps):
        if t % hold == 0:
            u = rng.uniform(-u_max, u_max, 2)
        sim.step(u)
        x, y = sim.block_xy
        for name, x0, y0, x1, y1 in boxes:
            depth = min(x + half - x0, x1 - (x - half), y + half - y0, y1 - (y - half))
            if depth > overlap:
                overlap, solid = float(depth), name
        for x0, x1, top in walls:
            mid = (x0 + x1) / 2
            below = max(y, y_prev) - half < top - FREE_SPACE_TOL
            crossings += int(below and (x - mid) * (x_prev - mid) < 0)
        speed = max(speed, float(np.hypot(*sim.block_velocity)))
        x_prev, y_prev = x, y
    return {
        "overlap": overlap,
        "solid": solid,
        "crossings": crossings,
        "speed_ratio": speed / (np.sqrt(2.0) * u_max),
    }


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
