"""Experiment ``pilco-pit``: a task a squashed linear policy cannot do, and an RBF policy can.

The puck of :class:`pegtutor.puck.PitEnv` starts at the bottom of a pit whose walls push
back harder than the puck can push; the target is at rest on the flat ground outside
(0.5 m to the right).  Getting out needs a swing (back up to the left, then run out with the
momentum) and then braking at the target: a velocity feedback of one sign in the pit and of
the other at the target.  PILCO learns, from scratch, with the saturating cost (width 0.2 m,
horizon 25 steps = 2.5 s), either

- the squashed linear policy ``u = sin(A x + b)`` (3 parameters, starting at zero), or
- a squashed RBF network with 12 centres (38 parameters, small random weights);

one random trial, then ``N_TRIALS`` learned trials, for ``SEEDS`` seeds.  As a reference
independent of PILCO, :func:`best_linear_cost` searches a grid of linear gains on the *true*
dynamics: the best squashed linear policy there is the bound any learner of that class
meets.

The helpers are shared with ``08_pilco.ipynb`` and ``tests/test_pilco.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pegtutor.parallel import map_seeds
from pegtutor.reproduce import Section, experiment
from pegtutor.storage import save_figure

HORIZON = 25
COST_WIDTH = 0.2
N_TRIALS = 5
N_BASIS = 12
SEEDS = (0, 1, 2, 3, 4)


def pit_policy(kind: str, seed: int, n_basis: int = N_BASIS):
    """The policy PILCO starts from: ``"linear"`` (zeros) or ``"rbf"`` (random centres
    around the pit, spread 0.25 m and 0.5 m/s, weights of size 0.1)."""
    from pegtutor.policies import LinearPolicy, RBFPolicy

    if kind == "linear":
        return LinearPolicy.zeros(2, 1, u_max=1.0)
    if kind == "rbf":
        return RBFPolicy.random(
            [0.1, 0.0], [0.25, 0.5], 1, n_basis=n_basis, u_max=1.0, weight_scale=0.1, seed=seed
        )
    raise ValueError(f"kind must be 'linear' or 'rbf', got {kind!r}")


def run_pilco_on_pit(
    kind: str,
    seed: int,
    n_trials: int = N_TRIALS,
    horizon: int = HORIZON,
    n_basis: int = N_BASIS,
    max_iter: int = 25,
):
    """PILCO on the pit with the ``kind`` of policy; returns ``(agent, rows)``.

    Each row (one per trial, trial 0 random): real cost, whether the puck got out of the pit
    (``x > 0.3`` m at some step), its final distance from the target and final speed, and
    the environment's success (within 5 cm, slower than 0.1 m/s at the end).
    """
    from pegtutor.costs import SaturatingCost
    from pegtutor.pilco import PILCO
    from pegtutor.puck import PitEnv

    env = PitEnv(max_steps=horizon)
    agent = PILCO(
        env,
        pit_policy(kind, seed, n_basis),
        SaturatingCost([env.target], width=COST_WIDTH),
        horizon,
        seed=seed,
        n_restarts=0,
        max_iter=max_iter,
        gp_n_restarts=0,
        progress=False,
    )
    agent.run(n_trials)
    rows = []
    for r in agent.history:
        s = np.array(r.states)
        rows.append(
            {
                "trial": r.trial,
                "kind": r.kind,
                "real_cost": r.real_cost,
                "out_of_pit": bool(s[:, 0].max() > 0.3),
                "final_distance": float(abs(s[-1, 0] - env.target)),
                "final_speed": float(abs(s[-1, 1])),
                "success": r.success,
            }
        )
    return agent, rows


def linear_costs(
    env, A: np.ndarray, K: np.ndarray, B: np.ndarray, horizon: int = HORIZON
) -> np.ndarray:
    """Real (noise-free) cost of ``u = u_max sin(a x + k v + b)`` for arrays of gains.

    All arrays have the same shape; the rollouts run side by side with the environment's own
    integration scheme (:meth:`pegtutor.puck.PitEnv.dynamics`, vectorised).
    """
    x = np.zeros(np.shape(A))
    v = np.zeros(np.shape(A))

    def c(x):
        return 1 - np.exp(-((x - env.target) ** 2) / COST_WIDTH**2)

    total = c(x)
    h = env.dt / env.substeps
    for _ in range(int(horizon)):
        u = env.u_max * np.sin(A * x + K * v + B)
        for _ in range(env.substeps):
            v = v + h * (u + env.field(x) - env.damping * v) / env.mass
            x = x + h * v
        total = total + c(x)
    return total


def best_linear_cost(env=None, gain: float = 8.0, n: int = 41, horizon: int = HORIZON) -> dict:
    """The lowest cost of a squashed linear policy on the true dynamics, over a grid.

    ``a, k`` on ``n`` points in ``[-gain, gain]`` and ``b`` on ``n`` points in ``[-pi, pi]``
    (the sine is periodic in ``b``).  Returns the cost and the gains ``a, k, b``.
    """
    from pegtutor.puck import PitEnv

    env = PitEnv(max_steps=horizon) if env is None else env
    g = np.linspace(-gain, gain, n)
    A, K, B = np.meshgrid(g, g, np.linspace(-np.pi, np.pi, n), indexing="ij")
    costs = linear_costs(env, A, K, B, horizon)
    i = np.unravel_index(np.argmin(costs), costs.shape)
    return {"cost": float(costs[i]), "a": float(A[i]), "k": float(K[i]), "b": float(B[i])}


def plot_pit_runs(runs: dict, env=None, axes=None):
    """Left: the pit's potential ``U(x)`` with the start and the target.  Right: position
    against time of the last learned trial of every run in ``runs``
    (``{label: TrialRecord history}``; labels starting with "linear" are drawn in blue,
    the others in orange, one legend entry per kind)."""
    from pegtutor.puck import PitEnv

    env = PitEnv() if env is None else env
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    xs = np.linspace(-0.45, 0.75, 300)
    axes[0].plot(xs, env.potential(xs), color="0.3")
    axes[0].plot([0.0], [env.potential(0.0)], "o", color="tab:blue", label="start (at rest)")
    axes[0].plot([env.target], [env.potential(env.target)], "*", ms=12, color="tab:green")
    axes[0].annotate(
        "target",
        (env.target, env.potential(env.target)),
        xytext=(-20, 8),
        textcoords="offset points",
        fontsize=8,
    )
    axes[0].plot(
        xs,
        env.potential(0.0) + env.u_max * np.abs(xs),
        ":",
        color="tab:red",
        label="U(0) + u_max |x|: above it, out of reach of position-only feedback",
    )
    axes[0].set_xlabel("x (m)")
    axes[0].set_ylabel("U(x) (J)")
    axes[0].legend(fontsize=7, loc="upper left")
    axes[0].set_title("the pit: walls steeper than the puck can push", fontsize=9)
    seen = set()
    for label, history in runs.items():
        s = np.array(history[-1].states)
        t = np.arange(len(s)) * env.dt
        kind = "linear" if label.startswith("linear") else "rbf"
        colour = "tab:blue" if kind == "linear" else "tab:orange"
        n = sum(k.startswith("linear") == (kind == "linear") for k in runs)
        name = label if n == 1 else f"{kind} policy ({n} runs)"
        axes[1].plot(t, s[:, 0], color=colour, alpha=0.8, label=None if kind in seen else name)
        seen.add(kind)
    axes[1].axhline(env.target, color="tab:green", ls="--", lw=1)
    axes[1].axhspan(
        env.target - env.success_radius,
        env.target + env.success_radius,
        color="tab:green",
        alpha=0.12,
    )
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("x (m)")
    axes[1].set_title("last learned trial of each run", fontsize=9)
    axes[1].legend(fontsize=7, loc="upper left")
    return axes


def pit_run(task: tuple[str, int]) -> tuple[list[dict], list]:
    """One run of ``pilco-pit``, ``task = (policy kind, seed)``: the per-trial rows and the
    trial records (what :func:`pegtutor.parallel.map_seeds` sends to a worker)."""
    kind, seed = task
    agent, rows = run_pilco_on_pit(kind, seed)
    return rows, agent.history


@experiment("pilco-pit", "PILCO in the pit: squashed linear vs RBF policy", order=82)
def run(out: Path) -> Section:
    from pegtutor.puck import PitEnv

    t0 = time.perf_counter()
    results, runs = {}, {}
    tasks = [(kind, seed) for kind in ("linear", "rbf") for seed in SEEDS]
    for (kind, seed), (rows, history) in zip(
        tasks, map_seeds(pit_run, tasks, desc="pilco-pit"), strict=True
    ):
        results[f"{kind} seed {seed}"] = rows
        runs[f"{kind} seed {seed}"] = history
    bound = best_linear_cost()
    table = [
        "| policy | seed | cost of the last trial | best learned cost | out of the pit (last trial) "
        "| final distance (cm) | final speed (m/s) | success (last trial) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, rows in results.items():
        kind, seed = key.split(" seed ")
        last = rows[-1]
        best = min(r["real_cost"] for r in rows if r["kind"] == "policy")
        table.append(
            f"| {kind} | {seed} | {last['real_cost']:.1f} | {best:.1f} | "
            f"{'yes' if last['out_of_pit'] else 'no'} | {100 * last['final_distance']:.1f} | "
            f"{last['final_speed']:.2f} | {'yes' if last['success'] else 'no'} |"
        )
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    plot_pit_runs(runs, env=PitEnv(max_steps=HORIZON), axes=axes)
    fig.tight_layout()
    save_figure(fig, out / "pilco_pit.png", dpi=100)
    plt.close(fig)
    md = (
        f"Pit task ({len(SEEDS)} seeds, one random trial then {N_TRIALS} learned trials of "
        f"{HORIZON / 10:.1f} s, saturating cost of width {COST_WIDTH} m on the position; "
        f"{time.perf_counter() - t0:.0f} s in all).  Reference: the best squashed linear "
        f"policy on the *true* dynamics (grid over a, k in [-8, 8], b in [-pi, pi]) has "
        f"cost {bound['cost']:.1f} (a = {bound['a']:.1f}, k = {bound['k']:.1f}, "
        f"b = {bound['b']:.2f}).\n\n" + "\n".join(table) + "\n\n![last trials](pilco_pit.png)"
    )
    return Section(md, {"runs": results, "best_linear_true_dynamics": bound})
