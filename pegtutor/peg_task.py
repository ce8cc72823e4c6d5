"""The peg-in-hole task's rules for PILCO: collisions predicted against the scene, a trial's outcome.

PILCO itself is generic (:mod:`pegtutor.pilco`); what "a collision" and "success" mean on the
arm's table lives here, beside the scene (:mod:`pegtutor.scene`).

Taught in ``08_pilco.ipynb`` and ``09_constrained_costs.ipynb``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pegtutor import validation as check

if TYPE_CHECKING:  # a type only: the task does not depend on the algorithm
    from pegtutor.pilco.trial import TrialRecord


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
