"""The peg-in-hole task's rules: success, collisions, their prediction, a trial's outcome.

PILCO itself is generic (:mod:`pegtutor.pilco`, any Gymnasium environment); what "success"
and "a collision" mean on the arm's table lives here, beside the scene
(:mod:`pegtutor.scene`), and is passed to PILCO like any other environment's rules::

    PILCO(env, policy, cost, horizon, success=success, collisions=wall_contacts(scene))

- :func:`success` -- the block came to rest on the target, in the hole;
- :func:`wall_contacts` -- steps in which the block or hand touched a wall or obstacle;
- :func:`collision_probability` -- the probability of such a contact under a predicted state;
- :func:`trial_outcome` -- how a trial ended, in words.

Taught in ``08_pilco.ipynb`` and ``09_constrained_costs.ipynb``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from pegtutor import validation as check

if TYPE_CHECKING:  # a type only: the task does not depend on the algorithm
    from pegtutor.pilco.trial import TrialRecord
    from pegtutor.scene import Scene

__all__ = ["collision_probability", "success", "trial_outcome", "wall_contacts"]


def success(infos: list[dict]) -> bool:
    """Success of a trial on the arm (:class:`pegtutor.arm.PegArmEnv`): at its last step the
    block is at rest on the target, in the hole (``info["at_target"]``: inside the hole,
    within ``target_tol`` of the target and slower than ``rest_speed``)."""
    return bool(infos) and bool(infos[-1].get("at_target", False))


def wall_contacts(scene: Scene) -> Callable[[list[dict]], int]:
    """``fn(infos) -> int``: steps in which the block or hand touches a wall or obstacle of
    ``scene`` (contacts with the table and the hole are part of the task, not collisions)."""
    names = {r.name for r in (*scene.walls, *scene.obstacles)}

    def count(infos: list[dict]) -> int:
        return sum(
            bool(names & set(i.get("block_contacts", []) + i.get("hand_contacts", [])))
            for i in infos
        )

    return count


def collision_probability(
    scene, means: np.ndarray, covs: np.ndarray, n_samples: int = 4000, seed: int = 0
) -> np.ndarray:
    """P(the block overlaps a wall or obstacle of ``scene``) under each predicted state.

    The block's centre is ``x[:2]`` of the Gaussian state ``N(means[t], covs[t])``; the
    probability is estimated with ``n_samples`` seeded samples per step.  Returns (T+1,).
    """
    means = check.array("means", means, ndim=2)
    covs = check.array("covs", covs, (len(means), means.shape[1], means.shape[1]))
    n_samples = check.integer("n_samples", n_samples, minimum=1)
    rng = np.random.default_rng(check.seed("seed", seed))
    half = scene.block_size / 2
    rects = [*scene.walls, *scene.obstacles]
    out = np.zeros(len(means))
    z = rng.standard_normal((n_samples, 2))
    for t, (m, S) in enumerate(zip(means, covs, strict=True)):
        L = np.linalg.cholesky(S[:2, :2] + 1e-12 * np.eye(2))
        p = m[:2] + z @ L.T
        hit = np.zeros(n_samples, dtype=bool)
        for r in rects:
            hit |= r.overlaps_box(p, half)
        out[t] = hit.mean()
    return out


def trial_outcome(record: TrialRecord, scene=None) -> str:
    """How a trial ended, in words: the reason behind ``record.success``.

    Success means the block came to rest on the target.  With a ``scene`` an unsuccessful
    trial says whether the block at least ended in the hole, and how far from the target
    (a block resting against the hole's far side is in the hole but 3.5 cm off target).
    """
    if record.success:
        return "success: at rest on the target"
    if scene is None or not record.states:
        return "no success: not at rest on the target"
    end = np.asarray(record.states[-1][:2], dtype=float)
    off = 100 * float(np.linalg.norm(end - np.asarray(scene.target, dtype=float)))
    if scene.block_in_hole(end):
        return f"in the hole, {off:.1f} cm from the target: not at rest on it (no success)"
    return f"not in the hole, {off:.0f} cm from the target (no success)"
