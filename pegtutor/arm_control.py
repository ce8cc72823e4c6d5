"""The arm's geometry, kinematics and low-level controller (pure numpy, no physics).

The sandbox arm (``pegtutor.arm``) is a planar arm with three revolute joints, its shoulder
mounted on the back wall of the workspace (see :class:`ArmGeometry`).  Its joint angles are
``q = (q1, q2, q3)`` (``theta`` in notebook 05 and ``notebooks/notation.md``, where ``q`` is moment
matching's): ``q1`` is the world angle of the upper arm, ``q2`` and ``q3`` are the elbow and
wrist angles relative to the previous link.  The third link is the hand; the block sits at its
end, in the gripper.  The *world angles* of the links are the running sums
``a = (q1, q1 + q2, q1 + q2 + q3)`` (``Theta`` in the notebook).  The block is *level* when the
hand points straight down, ``a3 = -pi/2``; its tilt is ``phi = a3 + pi/2``.

The learner never sees the joints (section 3-3 of the source: only the block's centre and
its velocity are measured).  It commands the block, and this module turns that command into
joint motion:

1. the command ``u`` is a velocity set-point for the block's centre (m/s);
2. over each control period the block's velocity is planned to move from its measured value
   towards ``u`` as a first-order lag with time constant ``response_time`` (so the velocity
   is a real part of the state, as in the source's ``x = (x_c, y_c, x'_c, y'_c)``);
3. a proportional term turns the tilt ``phi`` back to zero (the block is held level);
4. damped least squares on the arm's Jacobian turns the wanted block velocity and tilt rate
   into joint rates, which the joint motors then follow.

(The simulation adds one rule of its own: it drops the part of the wanted velocity that pushes
into a surface the block or hand touches -- see ``ArmSim._guard`` in :mod:`pegtutor.arm`.)

Taught in ``05_arm_sandbox.ipynb``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pegtutor.scene import Scene

__all__ = [
    "ArmGeometry",
    "TaskSpaceController",
    "WaypointController",
    "block_pose",
    "dls_solve",
    "forward_kinematics",
    "hole_waypoints",
    "inverse_kinematics",
    "jacobian",
]


@dataclass(frozen=True)
class ArmGeometry:
    """Dimensions, masses and limits of the three-link arm (SI units).

    Parameters
    ----------
    base
        World position of the shoulder.  The arm is mounted on the back wall of the
        workspace, at ``(0.5, 0.55)``: the upper arm and forearm swing in a plane just behind
        the scene (they pass behind the table and walls and never touch them), while the hand
        and the block move in the scene's plane and collide with everything in it.  From the
        middle of the workspace every point the block must visit -- the start above the table,
        the whole table top, the floor of the hole -- puts the wrist between 0.1 m and 0.6 m
        from the shoulder, inside the 0.8 m reach, and the elbow stays inside the picture.
    lengths
        Upper arm (shoulder to elbow), forearm (elbow to wrist) and hand (wrist to the
        block's centre).  The hand is long enough (0.225 m) that the block reaches the hole's
        floor while the wrist stays 5 cm above the table.
    widths
        Thickness of the three links (for collisions and drawing).
    masses
        Masses of the three links (kg); the hand's includes the gripper.
    block_mass
        Mass of the block (kg).
    elbow_limits
        ``(low, high)`` of the elbow angle ``q2`` in radians.  Keeping ``q2 < 0`` keeps the
        elbow on one side: the arm can never pass through the straight (singular) pose, and
        every block position has exactly one arm pose.  Shoulder and wrist turn freely.
    max_torque
        Torque limits of the three joint motors (N m).
    max_joint_speed
        Largest joint rate the controller asks for (rad/s).
    """

    base: tuple[float, float] = (0.5, 0.55)
    lengths: tuple[float, float, float] = (0.4, 0.4, 0.225)
    widths: tuple[float, float, float] = (0.03, 0.03, 0.02)
    masses: tuple[float, float, float] = (1.0, 0.8, 0.3)
    block_mass: float = 0.2
    elbow_limits: tuple[float, float] = (-3.0, -0.1)
    max_torque: tuple[float, float, float] = (40.0, 25.0, 8.0)
    max_joint_speed: float = 4.0

    def __post_init__(self) -> None:
        for name in ("lengths", "widths", "masses", "max_torque"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise ValueError(f"{name} must be three positive numbers, got {v.tolist()}")
        lo, hi = self.elbow_limits
        if not -np.pi <= lo < hi <= 0:
            raise ValueError(f"elbow_limits must satisfy -pi <= low < high <= 0, got {(lo, hi)}")
        if not (self.block_mass > 0 and self.max_joint_speed > 0):
            raise ValueError("block_mass and max_joint_speed must be positive")

    @property
    def reach(self) -> float:
        """Largest distance from the shoulder to the wrist (m)."""
        return float(self.lengths[0] + self.lengths[1])


def _as_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (3,):
        raise ValueError(f"joint angles must have shape (..., 3), got {q.shape}")
    return q


def forward_kinematics(q: np.ndarray, geometry: ArmGeometry | None = None) -> np.ndarray:
    """Positions of the shoulder, elbow, wrist and block centre for joint angles ``q``.

    Parameters
    ----------
    q
        Joint angles (..., 3) in radians.
    geometry
        The arm (default :class:`ArmGeometry`).

    Returns
    -------
    ndarray (..., 4, 2)
        Rows: shoulder, elbow, wrist, block centre, in world metres.
    """
    g = geometry or ArmGeometry()
    a = np.cumsum(_as_q(q), axis=-1)
    steps = np.stack([np.cos(a), np.sin(a)], axis=-1) * np.asarray(g.lengths)[:, None]
    base = np.broadcast_to(np.asarray(g.base, dtype=float), (*a.shape[:-1], 1, 2))
    return np.concatenate([base, base + np.cumsum(steps, axis=-2)], axis=-2)


def block_pose(q: np.ndarray, geometry: ArmGeometry | None = None) -> np.ndarray:
    """The block's pose ``(x, y, phi)`` (..., 3): centre in metres, tilt in radians (0 = level)."""
    q = _as_q(q)
    p = forward_kinematics(q, geometry)[..., 3, :]
    phi = q.sum(axis=-1) + np.pi / 2
    return np.concatenate([p, phi[..., None]], axis=-1)


def jacobian(q: np.ndarray, geometry: ArmGeometry | None = None) -> np.ndarray:
    """Jacobian (3, 3) of the block pose ``(x, y, phi)`` with respect to the joint angles.

    Column ``j`` is the pose's rate of change when joint ``j`` turns at 1 rad/s: every link
    from joint ``j`` outwards rotates, so ``d(x, y)/dq_j = sum_{i >= j} L_i (-sin a_i, cos a_i)``
    and ``d phi / dq_j = 1``.
    """
    g = geometry or ArmGeometry()
    q = _as_q(q)
    if q.shape != (3,):
        raise ValueError(f"jacobian() takes one configuration of shape (3,), got {q.shape}")
    # plain floats: this runs at every physics substep, where NumPy's overhead on 3-vectors
    # would dominate
    a1 = float(q[0])
    a2 = a1 + float(q[1])
    a3 = a2 + float(q[2])
    L1, L2, L3 = g.lengths
    x3, y3 = -L3 * math.sin(a3), L3 * math.cos(a3)
    x2, y2 = x3 - L2 * math.sin(a2), y3 + L2 * math.cos(a2)  # joint 2 moves links 2 and 3
    x1, y1 = x2 - L1 * math.sin(a1), y2 + L1 * math.cos(a1)  # joint 1 moves all three
    return np.array([[x1, x2, x3], [y1, y2, y3], [1.0, 1.0, 1.0]])


def inverse_kinematics(
    block_xy: np.ndarray, geometry: ArmGeometry | None = None, tilt: float = 0.0
) -> np.ndarray:
    """Joint angles (3,) that put the block's centre at ``block_xy (2,)`` with tilt ``tilt``.

    The wrist must be at ``block - L3 (cos a3, sin a3)`` with ``a3 = tilt - pi/2``; the upper
    arm and forearm reach it as a two-link arm (law of cosines), on the elbow branch allowed
    allowed by the elbow limits (``q2 < 0``); shoulder and wrist angles are given in
    ``(-pi, pi]``.  Raises ``ValueError`` if the point is out of reach or the elbow limits
    forbid it.
    """
    g = geometry or ArmGeometry()
    p = np.asarray(block_xy, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(f"block_xy must be a finite (x, y) pair, got {block_xy!r}")
    L1, L2, L3 = g.lengths
    a3 = tilt - np.pi / 2
    wrist = p - L3 * np.array([np.cos(a3), np.sin(a3)])
    d = wrist - np.asarray(g.base, dtype=float)
    r2 = float(d @ d)
    c2 = (r2 - L1**2 - L2**2) / (2 * L1 * L2)
    if not -1.0 <= c2 <= 1.0:
        raise ValueError(
            f"the block at {tuple(p.round(3))} is out of the arm's reach "
            f"(wrist {np.sqrt(r2):.3f} m from the shoulder, reach {L1 - L2:.2f}..{L1 + L2:.2f} m)"
        )
    q2 = -np.arccos(c2)
    lo, hi = g.elbow_limits
    if not lo <= q2 <= hi:
        raise ValueError(
            f"the block at {tuple(p.round(3))} needs the elbow at {q2:.3f} rad, outside its "
            f"limits {lo}..{hi} rad"
        )
    q1 = np.arctan2(d[1], d[0]) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    q3 = a3 - q1 - q2
    q = np.array([q1, q2, q3])
    q[[0, 2]] = (q[[0, 2]] + np.pi) % (2 * np.pi) - np.pi
    return q


def dls_solve(J: np.ndarray, v: np.ndarray, damping: float) -> np.ndarray:
    """Damped least squares: ``qdot = J^T (J J^T + rho^2 I)^{-1} v``.

    Near a singularity (a stretched arm) plain inversion asks for huge joint rates; the
    damping ``rho`` (notebook 05's symbol) trades a small tracking error for bounded rates.
    """
    JJt = J @ J.T
    JJt[np.diag_indices_from(JJt)] += damping**2
    return J.T @ np.linalg.solve(JJt, v)


@dataclass(frozen=True)
class TaskSpaceController:
    """Turns the block velocity command ``u`` into joint rates (see the module docstring).

    Parameters
    ----------
    response_time
        Time constant ``tau`` (s) of the block's velocity response: each substep of length
        ``h`` the wanted velocity moves a fraction ``h / tau`` of the way to ``u`` (see
        :meth:`velocity_plan`).
    level_gain
        Gain (1/s) of the tilt correction ``phi_dot = -level_gain * phi``.
    damping
        ``rho`` of the damped least squares (m).
    """

    response_time: float = 0.1
    level_gain: float = 10.0
    damping: float = 0.01

    def __post_init__(self) -> None:
        for name in ("response_time", "level_gain", "damping"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")

    def velocity_plan(self, velocity: np.ndarray, u: np.ndarray, h: float, n: int) -> np.ndarray:
        """The block velocities (n, 2) wanted at the ends of the ``n`` substeps of one period.

        A first-order response from the measured ``velocity (2,)`` towards the command
        ``u (2,)``: ``v_{j+1} = v_j + (h / tau) (u - v_j)``.  The plan starts afresh from the
        measured velocity every control period, so the next period depends only on the state
        ``x`` and the command -- the property the GP model of notebook 06 relies on.
        """
        alpha = min(1.0, h / self.response_time)
        keep = (1.0 - alpha) ** np.arange(1, n + 1)[:, None]
        return np.asarray(u, dtype=float) + keep * (np.asarray(velocity, dtype=float) - u)

    def joint_rates(
        self,
        q: np.ndarray,
        v_wanted: np.ndarray,
        h: float,
        geometry: ArmGeometry | None = None,
    ) -> np.ndarray:
        """Joint rates (3,) that give the block velocity ``v_wanted (2,)`` and level it.

        ``q`` (3,) are the joint angles at the start of a substep of ``h`` seconds.  The
        tilt is corrected at the rate ``-level_gain * phi``.  Rates are scaled down together
        (keeping the direction) if one exceeds the arm's ``max_joint_speed``.
        """
        g = geometry or ArmGeometry()
        tilt = float(np.sum(q)) + np.pi / 2
        tilt = (tilt + np.pi) % (2 * np.pi) - np.pi
        task = np.array([v_wanted[0], v_wanted[1], -self.level_gain * tilt])
        qdot = dls_solve(jacobian(q, g), task, self.damping)
        # the arm moves during the substep: solve again with the Jacobian where the arm will
        # be at its end, so that the block's velocity there is the wanted one to O(h^2)
        qdot = dls_solve(jacobian(q + h * qdot, g), task, self.damping)
        fastest = np.max(np.abs(qdot))
        if fastest > g.max_joint_speed:
            qdot *= g.max_joint_speed / fastest
        return qdot


class WaypointController:
    """A scripted policy: drive the block through waypoints with a proportional velocity command.

    ``controller(obs) -> u``: ``u = clip(gain * (w - p), -speed, speed)`` towards the current
    waypoint ``w``; it moves on to the next once the block's centre ``p`` is within ``tol`` of
    it, and holds the last one.  Call :meth:`reset` before a new episode.

    Parameters
    ----------
    waypoints
        Points (k, 2) in metres.
    speed
        Largest command per axis (m/s).
    gain
        Proportional gain (1/s).
    tol
        Distance (m) at which a waypoint counts as reached.
    """

    def __init__(
        self,
        waypoints: Sequence[Sequence[float]],
        speed: float = 0.3,
        gain: float = 3.0,
        tol: float = 0.02,
    ):
        w = np.asarray(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or len(w) == 0 or not np.all(np.isfinite(w)):
            raise ValueError(f"waypoints must be finite points of shape (k, 2), got {w.shape}")
        if not (speed > 0 and gain > 0 and tol > 0):
            raise ValueError("speed, gain and tol must be positive")
        self.waypoints = w
        self.speed, self.gain, self.tol = float(speed), float(gain), float(tol)
        self.index = 0

    def reset(self) -> None:
        """Start again from the first waypoint."""
        self.index = 0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        p = np.asarray(obs, dtype=float)[:2]
        while self.index < len(self.waypoints) - 1 and (
            np.linalg.norm(self.waypoints[self.index] - p) < self.tol
        ):
            self.index += 1
        u = self.gain * (self.waypoints[self.index] - p)
        return np.clip(u, -self.speed, self.speed)


def hole_waypoints(scene: Scene, clearance: float = 0.05) -> np.ndarray:
    """Waypoints (3, 2) that carry the block from the start into the hole of ``scene``.

    Up (or across) to a point above the hole, high enough to clear every wall and obstacle
    by ``clearance``, then straight down onto the target.
    """
    tops = [r.y1 for r in scene.solids() if r.y1 < scene.height]
    safe = max(tops) + scene.block_size / 2 + clearance
    y = max(scene.start[1], safe)
    return np.array([[scene.start[0], y], [scene.hole_x, y], scene.target])
