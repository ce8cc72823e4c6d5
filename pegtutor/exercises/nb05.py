"""Checkers for the exercises of ``05_arm_sandbox.ipynb``."""

from __future__ import annotations

import numpy as np

from pegtutor.arm import PegArmEnv, collect_transitions
from pegtutor.arm_control import ArmGeometry, forward_kinematics
from pegtutor.exercises import exercise
from pegtutor.scene import default_scene, obstacle_scene

#: The joint angles of exercise 05.forward-kinematics (radians).
Q_EXERCISE = (2.5, -2.0, -2.07)
#: The data of exercise 05.deltas: random exploration, 2 episodes of 20 steps, seed 5.
DELTA_EPISODES, DELTA_HORIZON, DELTA_SEED = 2, 20, 5


def _pair(answer: object, what: str) -> np.ndarray:
    a = np.asarray(answer, dtype=float)
    if a.shape != (2,):
        raise ValueError(f"give {what} as two numbers (x, y), got shape {a.shape}")
    return a


@exercise(
    "05.forward-kinematics",
    hint="add up the three links: each is L_i (cos a_i, sin a_i) with a_i the running sum "
    "q1, q1 + q2, q1 + q2 + q3, starting from the shoulder at ArmGeometry().base.",
)
def _forward_kinematics(answer: object) -> tuple[bool, str]:
    right = forward_kinematics(np.array(Q_EXERCISE), ArmGeometry())[3]
    a = _pair(answer, "the block's centre")
    if np.allclose(a, right, atol=1e-3):
        return True, f"The block is at ({right[0]:.3f}, {right[1]:.3f}) m."
    return False, f"({a[0]:.3f}, {a[1]:.3f}) is not where these joint angles put the block."


@exercise(
    "05.fewest-steps",
    hint="each component of u is bounded by u_max on its own, so x and y can both move at "
    "0.3 m/s at once; the longer of the two distances decides. Round up to whole steps.",
)
def _fewest_steps(answer: object) -> tuple[bool, str]:
    scene, env = default_scene(), PegArmEnv()
    gap = np.abs(scene.target - scene.start_xy)
    right = int(np.ceil(np.max(gap) / (env.u_max * env.dt) - 1e-9))
    if int(answer) != answer:
        raise TypeError("give a whole number of steps")
    if int(answer) == right:
        return True, (
            f"{right} steps ({right * env.dt:.1f} s), and more in practice: the velocity lags "
            "the command and the table is in the way."
        )
    return False, f"{answer} steps is not the lower bound."


@exercise(
    "05.first-hit",
    hint="run PegArmEnv(obstacle_scene()) with the straight-line command and look at "
    "info['block_contacts'] in the first step where info['collisions'] > 0.",
)
def _first_hit(answer: object) -> tuple[bool, str]:
    if not isinstance(answer, str):
        raise TypeError("give the solid's name as a string, e.g. 'table left'")
    right = obstacle_scene().walls[0].name
    if answer.strip().lower() == right:
        return True, f"The block hits the {right!r} before anything else."
    return False, f"{answer!r} is not the first solid the straight line runs into."


@exercise(
    "05.deltas",
    hint="the GP learns Delta_t = x_t - x_{t-1}, the next state minus the current one: "
    "subtract data.X from data.X_next (row by row).",
)
def _deltas(answer: object) -> tuple[bool, str]:
    env = PegArmEnv(horizon=DELTA_HORIZON)
    data = collect_transitions(env, None, n_episodes=DELTA_EPISODES, seed=DELTA_SEED)
    right = data.X_next - data.X
    a = np.asarray(answer, dtype=float)
    if a.shape != right.shape:
        raise ValueError(f"the targets have shape {right.shape}, got {a.shape}")
    if np.allclose(a, right, atol=1e-6):
        return True, "These (n, 4) targets, with inputs (x_t, u_t) of shape (n, 6), train the GP."
    if np.allclose(a, -right, atol=1e-6):
        return False, "The sign is flipped: it is the next state minus the current one."
    return False, "These are not the next states minus the current ones (data.X_next - data.X)."
