"""Experiment ``gp-dynamics``: the GP model of the arm, and moment matching checked by Monte Carlo.

Fits the GP of ``06_gaussian_processes.ipynb`` to random transitions of the arm sandbox,
scores it on held-out transitions, and checks the moments of ``07_moment_matching.ipynb``
(mean, covariance, input-output covariance at a Gaussian input) against Monte Carlo; draws
Fig 3-2.  Everything is computed from scratch (about half a minute).
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pegtutor.arm import PegArmEnv, collect_transitions
from pegtutor.gp import GaussianProcess, plot_held_out
from pegtutor.moment_matching import (
    moment_match,
    monte_carlo_moments,
    plot_figure_3_2,
    sample_outputs,
    time_moment_match,
)
from pegtutor.reproduce import Section, experiment
from pegtutor.storage import save_figure
from pegtutor.widgets.moment_matching import figure_3_2_gp

OUTPUTS = ["Δx_c", "Δy_c", "Δẋ_c", "Δẏ_c"]


@experiment("gp-dynamics", "The GP dynamics model and moment matching (Eq 3-8 to 3-17)", order=60)
def run(out: Path) -> Section:
    env = PegArmEnv()
    train = collect_transitions(env, n_episodes=6, seed=0, max_steps=40)
    test = collect_transitions(env, n_episodes=4, seed=100, max_steps=40)
    X, Y = np.c_[train.X, train.U], train.deltas
    Xt, Yt = np.c_[test.X, test.U], test.deltas
    t0 = time.perf_counter()
    gp = GaussianProcess(seed=0).fit(X, Y)
    fit_s = time.perf_counter() - t0

    mean, var = gp.predict(Xt)
    rmse = np.sqrt(((mean - Yt) ** 2).mean(0))
    baseline = np.sqrt((Yt**2).mean(0))
    inside = (np.abs(mean - Yt) <= 2 * np.sqrt(var)).mean(0)
    axes = plot_held_out(gp, Xt, Yt, names=OUTPUTS)
    axes[0].figure.tight_layout()
    save_figure(axes[0].figure, out / "gp_held_out.png", dpi=110)
    plt.close(axes[0].figure)

    m, S = X[50], np.diag((0.2 * X.std(0)) ** 2)
    mm = moment_match(gp, m, S)
    x, y = sample_outputs(gp, m, S, n_samples=20_000, seed=1)
    mc = monte_carlo_moments(x, y)
    z = np.concatenate(
        [((getattr(mm, k) - mc[k][0]) / mc[k][1]).ravel() for k in ("mean", "cov", "cross_cov")]
    )
    t_plain = 1e3 * time_moment_match(gp, m, S)  # median of warm calls, as notebook 07 prints
    t_grad = 1e3 * time_moment_match(gp, m, S, grad=True)

    fig = plot_figure_3_2(figure_3_2_gp(), 0.6, 0.35**2, n_samples=20_000, seed=0, xlim=(-3.8, 3.8))
    save_figure(fig, out / "fig_3_2.png", dpi=110)
    plt.close(fig)

    rows = ["| output | held-out RMSE | no-change RMSE | within 2 sd |", "|---|---|---|---|"]
    for name, r, b, c in zip(OUTPUTS, rmse, baseline, inside, strict=True):
        rows.append(f"| {name} | {r:.2e} | {b:.2e} | {100 * c:.0f} % |")
    md = (
        f"A GP with SE-ARD kernels (one per state change) fitted in {fit_s:.1f} s to "
        f"{len(X)} random transitions of the arm sandbox, scored on {len(Xt)} held-out ones:\n\n"
        + "\n".join(rows)
        + "\n\n![held-out predictions](gp_held_out.png)\n\n"
        f"Moment matching at a Gaussian input (6-D) against 20 000 Monte Carlo draws: "
        f"{z.size} moments, largest |z| = {np.abs(z).max():.1f}, "
        f"{100 * np.mean(np.abs(z) < 2):.0f} % within 2 standard errors. One call takes "
        f"{t_plain:.1f} ms ({t_grad:.1f} ms with all derivatives) for n = {len(X)}.\n\n"
        "![Fig 3-2](fig_3_2.png)"
    )
    return Section(
        md,
        {
            "n_train": len(X),
            "heldout_rmse": rmse.tolist(),
            "heldout_within_2sd": inside.tolist(),
            "mc_max_abs_z": float(np.abs(z).max()),
            "moment_match_ms": t_plain,
            "moment_match_grad_ms": t_grad,
        },
    )
