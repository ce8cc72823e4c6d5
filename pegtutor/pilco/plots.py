"""Pictures of a PILCO run: a predicted trajectory, the history of costs, one trial; replay.

Taught in ``08_pilco.ipynb``.
"""

from __future__ import annotations

import numpy as np

from pegtutor.peg_task import trial_outcome
from pegtutor.pilco.propagation import Prediction, policy_input
from pegtutor.pilco.trial import TrialRecord
from pegtutor.policies import Policy


# -- pictures -------------------------------------------------------------------------------------
def _ellipse(ax, mean, cov, n_sd=2.0, **kw):
    from matplotlib.patches import Ellipse

    vals, vecs = np.linalg.eigh(cov)
    vals = np.maximum(vals, 0.0)
    angle = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
    w, h = 2 * n_sd * np.sqrt(vals[::-1])
    ax.add_patch(Ellipse(mean, w, h, angle=angle, **kw))


def plot_prediction(
    pred: Prediction,
    ax=None,
    scene=None,
    real: np.ndarray | None = None,
    particles: np.ndarray | None = None,
    dims: tuple[int, int] = (0, 1),
    every: int = 1,
    label: str = "predicted mean",
):
    """Draw a predicted trajectory: means joined by a line, 2-sd ellipses of ``p(x_t)``.

    Optional: the ``scene`` underneath, a ``real`` trajectory (T+1, D) and Monte Carlo
    ``particles`` (T+1, n, D) from :func:`simulate_gp`.  Returns the axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    if scene is not None:
        from pegtutor.scene import draw_scene

        draw_scene(scene, ax=ax)
    i, j = dims
    if particles is not None:
        pts = particles[::every, :200]
        ax.plot(
            pts[..., i].ravel(), pts[..., j].ravel(), ".", ms=1, color="0.4", alpha=0.3, zorder=4
        )
    ax.plot(
        pred.means[:, i], pred.means[:, j], "-", color="tab:purple", lw=1.5, zorder=5, label=label
    )
    for t in range(0, len(pred.means), every):
        _ellipse(
            ax,
            pred.means[t, [i, j]],
            pred.covs[t][np.ix_([i, j], [i, j])],
            fill=False,
            color="tab:purple",
            lw=0.8,
            alpha=0.8,
            zorder=5,
        )
    if real is not None:
        real = np.asarray(real)
        ax.plot(
            real[:, i], real[:, j], "o-", ms=2.5, color="tab:orange", lw=1, zorder=6, label="real"
        )
    ax.legend(fontsize=8, loc="lower left")
    return ax


def plot_history(history: list[TrialRecord], ax=None):
    """Real cost per trial, and the cost the model predicted (with its spread bound)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    trials = [r.trial for r in history]
    ax.plot(trials, [r.real_cost for r in history], "o-", color="tab:orange", label="real cost")
    learned = [r for r in history if r.predicted_cost is not None]
    if learned:
        ax.errorbar(
            [r.trial for r in learned],
            [r.predicted_cost for r in learned],
            yerr=[r.predicted_sd for r in learned],
            fmt="s--",
            color="tab:purple",
            capsize=3,
            label="predicted J (spread bound)",
        )
    for r in history:
        if r.success:
            ax.annotate(
                "success",
                (r.trial, r.real_cost),
                textcoords="offset points",
                xytext=(0, 8),
                ha="center",
                fontsize=8,
                color="tab:green",
            )
    ax.set_xlabel("trial")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # trials are whole numbers
    ax.set_ylabel("sum of costs over the horizon")
    ax.legend(fontsize=8)
    return ax


def draw_trial(record: TrialRecord, scene=None, ax=None):
    """One trial of the history: the real trajectory and, for a learned trial, the model's
    prediction for it (means and 2-sd ellipses)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    real = np.array(record.states)
    if record.predicted_means:
        means, covs = np.array(record.predicted_means), np.array(record.predicted_covs)
        n = len(means)
        pred = Prediction(
            means, covs, np.zeros(n), np.zeros(n), np.zeros((0, 2)), np.zeros((0, 2, 2)), 0.0
        )
        plot_prediction(pred, ax=ax, scene=scene, real=real)
    else:
        if scene is not None:
            from pegtutor.scene import draw_scene

            draw_scene(scene, ax=ax)
        ax.plot(
            real[:, 0],
            real[:, 1],
            "o-",
            ms=2.5,
            color="tab:orange",
            lw=1,
            zorder=6,
            label="real (random commands)",
        )
        ax.legend(fontsize=8, loc="lower left")
    ax.set_title(
        f"trial {record.trial} ({record.kind}): cost {record.real_cost:.1f}, "
        f"{record.collisions} contact steps\n{trial_outcome(record, scene)}",
        fontsize=9,
    )
    if not ax.get_xlabel():
        ax.set_xlabel("x (m)")
    if not ax.get_ylabel():
        ax.set_ylabel("y (m)")
    return ax


def replay(
    env, policy: Policy, steps: int, seed: int = 0, angle_dims: tuple[int, ...] = ()
) -> tuple[np.ndarray, list]:
    """Run ``policy`` on ``env`` for ``steps`` steps; return the states and rendered frames
    (with ``angle_dims`` the policy reads :func:`policy_input` of the state)."""
    obs, _ = env.reset(seed=seed)
    states, frames = [np.asarray(obs, float)], [env.render()]
    low, high = env.action_space.low, env.action_space.high
    for _ in range(int(steps)):
        u = policy(policy_input(np.asarray(obs, float), angle_dims))
        obs, _, term, trunc, _ = env.step(np.clip(u, low, high))
        states.append(np.asarray(obs, float))
        frames.append(env.render())
        if term or trunc:
            break
    return np.array(states), frames
