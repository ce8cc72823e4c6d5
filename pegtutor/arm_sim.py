"""The arm's physics: a pymunk simulation of the arm holding the block in a scene.

The sandbox under :class:`pegtutor.arm.PegArmEnv` (section 3-3 of the source).  A three-link
arm (geometry, kinematics and the low-level controller are in :mod:`pegtutor.arm_control`)
holds the block in its gripper; the block is attached, not grasped, and is kept level.  The
physics is pymunk 7:

- the table, the hole, the side walls and any walls or obstacles come from
  :meth:`pegtutor.scene.Scene.solids` (plus a ceiling at the top of the workspace that only
  the block touches, so it stays in the picture);
- the upper arm and forearm move in a plane just behind the scene and touch nothing; the
  hand and the block move in the scene's plane and collide with every solid;
- each joint has a velocity motor with a torque limit; gravity pulls on everything;
- time advances in control periods of ``dt`` seconds (default 0.1 s), each split into
  ``substeps`` fixed physics steps (default 10 of 0.01 s).  With a fixed step the simulation
  is deterministic: the same start and the same commands give the same trajectory.

:class:`ArmSim` is the simulation, :class:`StepContacts` what touched what during one control
period, and :func:`random_command_excursion` measures the simulation's limits
(``U_MAX_LIMIT``, ``FREE_SPACE_TOL``).  Everything here is re-exported by :mod:`pegtutor.arm`.

Taught in ``05_arm_sandbox.ipynb``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pymunk

from pegtutor import validation as check
from pegtutor.arm_control import (
    ArmGeometry,
    TaskSpaceController,
    forward_kinematics,
    inverse_kinematics,
)
from pegtutor.scene import Rect, Scene, default_scene

__all__ = [
    "FREE_SPACE_TOL",
    "U_MAX_LIMIT",
    "ArmSim",
    "StepContacts",
    "random_command_excursion",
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
