"""Experiments ``pilco-arm``, ``pilco-arm-linear``, ``pilco-arm-settings``: the block into the hole.

The arm sandbox (:class:`pegtutor.arm.PegArmEnv`, default scene, no obstacles), the source's
saturating cost averaged over two widths (``COST_WIDTHS``: 0.25 m to find the hole, 0.05 m so
that the last centimetres still pay; with 0.25 m alone a block resting against the hole's far
side, 3.5 cm from the target, is almost as cheap as one on it), one trial of random commands,
then up to ``MAX_TRIALS`` learned trials of 4 s each (10 trials in all), for ``SEEDS`` seeds
(``LINEAR_SEEDS`` for the linear policy: a seed it fails takes all ten trials, about 2 min).
A run stops at its first success (the block rests within 2 cm of the target on the hole's
floor: the environment's ``info["success"]``).  Reported per seed: the trial of the first
success and of the first trial that ends with the block in the hole, the seconds of
experience (random trial included) up to the first success, and where the block ended.

- ``pilco-arm``: an RBF policy of 20 centres squashed by ``0.3 sin`` (:func:`arm_rbf_policy`).
  Both its size and the policy search's iteration limit were chosen by measuring (experiment
  ``pilco-arm-settings``): with 10 centres and 40 iterations one seed of five ended every
  trial against the hole's far side, with 20 centres and 40 iterations one of ten, with 20
  centres and 80 iterations none of ten.  The search is the limit there, not the model class:
  with the same model and policy, 80 iterations instead of 40 got seed 6 off the wall (a
  policy that pushes into a wall can change a little without moving the block at all, so
  the predicted cost is nearly flat around it: a local optimum);
- ``pilco-arm-linear``: the squashed linear policy ``u = 0.3 sin(A x + b)`` starting at zero.
  Its weak spot is precision: a sine of a linear function cannot be steep near the target
  (to stop there) and saturated far from it (to get there fast) -- a large gain wraps the
  sine round -- so in some seeds its fixed point stays beyond the target and the block rests
  against the hole's far side.

Both use the same model: a full GP until the data pass ``MAX_DATA`` (150) transitions, then
FITC on all of them with ``N_PSEUDO`` (150) pseudo-inputs (:class:`pegtutor.sparse_gp.SparseGP`),
as Deisenroth's code switches at 300.  A seed that keeps failing then keeps all its data at
the cost of a 150-point model.  Measured against the full GP on a sliding window of 300 that
it replaces:

- ``pilco-arm``: eight seeds succeed after one learned trial and never switch; seeds 5 and 6
  succeed after four with either model (their last fit saw 160 transitions);
- ``pilco-arm-linear``: three seeds of five at rest on the target instead of two (after 1, 6
  and 8 learned trials, against 1 and 6);
- ``tests/benchmarks/bench_pilco.py`` times an iteration at 300 transitions both ways.

One seed from scratch is :func:`arm_seed`; the loop itself, :func:`run_pilco_on_arm`, is
shared with ``pilco_wall`` and notebooks 08-10.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pegtutor.parallel import map_seeds
from pegtutor.reproduce import Section, experiment
from pegtutor.storage import save_figure

HORIZON = 40
MAX_TRIALS = 9  # learned trials: with the random one, at most 10 trials in all
SEEDS = tuple(range(10))
LINEAR_SEEDS = SEEDS[:5]
COST_WIDTHS = (0.05, 0.25)
# The RBF policy's centres and the policy search's L-BFGS-B iterations (pilco-arm-settings
# measures smaller values)
POLICY_MAX_ITER = 80
N_CENTRES = 20
# The model: a full GP up to MAX_DATA transitions, then FITC on all of them with N_PSEUDO
# pseudo-inputs (Deisenroth's code switches the same way, at 300; see the module docstring).
MAX_DATA = 150
N_PSEUDO = 150


def run_pilco_on_arm(
    scene,
    cost,
    seed: int,
    n_trials: int,
    horizon: int = HORIZON,
    stop_on_success: bool = False,
    max_iter: int = 40,
    progress: bool = False,
    policy=None,
    n_restarts: int = 0,
    max_data: int = 300,
    n_pseudo: int | None = None,
):
    """PILCO on the arm in ``scene`` with ``cost``; returns ``(agent, rows)``.

    One random trial, then up to ``n_trials`` learned ones.  ``policy`` defaults to the
    squashed linear policy starting at zero; ``n_restarts`` and ``max_iter`` set the policy search;
    ``max_data`` and ``n_pseudo`` the model (:class:`pegtutor.pilco.PILCO`'s: a full GP on at
    most ``max_data`` transitions, then a sliding window, or FITC on all of them with
    ``n_pseudo`` pseudo-inputs).  Each row: trial, real and
    predicted cost, success (at target), in_hole (final state), wall collisions, the largest
    predicted probability of touching a wall along the horizon, wall time.
    """
    from pegtutor.arm import PegArmEnv
    from pegtutor.peg_task import collision_probability, success, wall_contacts
    from pegtutor.pilco import PILCO
    from pegtutor.policies import LinearPolicy

    env = PegArmEnv(scene=scene, horizon=horizon)
    agent = PILCO(
        env,
        LinearPolicy.zeros(4, 2, u_max=env.u_max) if policy is None else policy,
        cost,
        horizon,
        seed=seed,
        n_restarts=n_restarts,
        max_iter=max_iter,
        gp_n_restarts=0,
        max_data=max_data,
        n_pseudo=n_pseudo,
        success=success,
        collisions=wall_contacts(scene),
        progress=progress,
    )
    agent.run(0)
    for _ in range(n_trials):
        agent.run(1)
        if stop_on_success and agent.history[-1].success:
            break
    rows = []
    for r in agent.history:
        p_hit = None
        if r.predicted_means and (scene.walls or scene.obstacles):
            p_hit = float(
                collision_probability(
                    scene, np.array(r.predicted_means), np.array(r.predicted_covs)
                ).max()
            )
        rows.append(
            {
                "trial": r.trial,
                "kind": r.kind,
                "real_cost": r.real_cost,
                "predicted_cost": r.predicted_cost,
                "success": r.success,
                "in_hole": bool(scene.block_in_hole(np.array(r.states[-1][:2]))),
                "collisions": r.collisions,
                "p_collision": p_hit,
                "seconds": r.seconds,
            }
        )
    return agent, rows


def first(rows, key):
    """The first learned trial whose ``key`` is true (None if none)."""
    return next((r["trial"] for r in rows if r["kind"] == "policy" and r[key]), None)


def arm_rbf_policy(seed: int, n_basis: int = N_CENTRES, u_max: float = 0.3):
    """The RBF policy the arm experiment starts from: ``n_basis`` centres drawn around the
    middle of the way from start to hole (0.45, 0.5) m, standard deviations 0.2 m and
    0.2 m/s, length scales the same, small random weights (0.1): close to ``u = 0``."""
    from pegtutor.policies import RBFPolicy

    return RBFPolicy.random(
        [0.45, 0.5, 0.0, 0.0], [0.2, 0.2, 0.2, 0.2], 2, n_basis, u_max, 0.1, seed=seed
    )


def arm_seed(seed: int, policy=None, max_iter: int = POLICY_MAX_ITER) -> tuple[object, dict]:
    """One seed of the from-scratch arm experiment; returns ``(agent, result)``.

    ``policy`` None is the squashed linear policy.  ``result``: the first learned trial in the
    hole and the first success (None if none), the seconds of experience up to the success
    (random trial included), the final distance from the target (m), the per-trial rows and
    the wall time (s).
    """
    from pegtutor.costs import SaturatingCost
    from pegtutor.scene import default_scene

    scene = default_scene()
    t0 = time.perf_counter()
    agent, rows = run_pilco_on_arm(
        scene,
        SaturatingCost(scene.target, width=COST_WIDTHS),
        seed,
        MAX_TRIALS,
        stop_on_success=True,
        policy=policy,
        max_iter=max_iter,
        max_data=MAX_DATA,
        n_pseudo=N_PSEUDO,
    )
    success = first(rows, "success")
    experience = None
    if success is not None:
        experience = sum(len(r.states) - 1 for r in agent.history[: success + 1]) * agent.env.dt
    final = np.array(agent.history[-1].states[-1][:2])
    return agent, {
        "first_in_hole": first(rows, "in_hole"),
        "first_success": success,
        "experience_s": experience,
        "final_distance": float(np.linalg.norm(final - scene.target)),
        "rows": rows,
        "wall_s": time.perf_counter() - t0,
    }


def arm_run(
    seed: int, kind: str = "rbf", n_centres: int = N_CENTRES, max_iter: int = POLICY_MAX_ITER
) -> dict:
    """One seed of ``pilco-arm`` (``kind="rbf"``) or ``pilco-arm-linear`` (``"linear"``).

    The top-level function that :func:`pegtutor.parallel.map_seeds` sends to a worker:
    :func:`arm_seed`'s result, plus ``"history"``, the agent's trial records (for drawing).
    """
    policy = arm_rbf_policy(seed, n_basis=n_centres) if kind == "rbf" else None
    agent, res = arm_seed(seed, policy, max_iter)
    return {**res, "history": agent.history}


def arm_table(kind: str, out: Path, stem: str) -> Section:
    """The from-scratch arm experiment with the ``kind`` of policy ("rbf" or "linear")."""
    from pegtutor.pilco import draw_trial
    from pegtutor.scene import default_scene

    scene = default_scene()
    table = [
        "| seed | first trial in the hole | first success (at target) | seconds of experience to success | final distance from the target (cm) | wall time (s) |",
        "|---|---|---|---|---|---|",
    ]
    results = {}
    shown, shown_seed = None, None  # the seed that needed the most trials is drawn
    t_all = time.perf_counter()
    seeds = SEEDS if kind == "rbf" else LINEAR_SEEDS
    runs = map_seeds(arm_run, seeds, desc=stem, kind=kind)
    for seed, res in zip(seeds, runs, strict=True):
        history = res.pop("history")
        results[f"seed {seed}"] = res
        hole, success, experience = res["first_in_hole"], res["first_success"], res["experience_s"]
        table.append(
            f"| {seed} | {hole if hole is not None else '-'} | {success if success is not None else f'none in {MAX_TRIALS + 1}'} "
            f"| {f'{experience:.1f}' if experience is not None else '-'} | {100 * res['final_distance']:.1f} "
            f"| {res['wall_s']:.0f} |"
        )
        if shown is None or len(history) > len(shown):
            shown, shown_seed = history, seed
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    draw_trial(shown[1], scene=scene, ax=axes[0])
    draw_trial(shown[-1], scene=scene, ax=axes[1])
    fig.tight_layout()
    save_figure(fig, out / f"{stem}.png", dpi=100)
    plt.close(fig)
    n_ok = sum(v["first_success"] is not None for v in results.values())
    n_hole = sum(v["first_in_hole"] is not None for v in results.values())
    name = (
        f"an RBF policy ({N_CENTRES} centres, squashed by 0.3 sin)"
        if kind == "rbf"
        else "the squashed linear policy"
    )
    md = (
        f"Saturating cost averaged over the widths {COST_WIDTHS} m (a wide term to find the "
        f"hole, a narrow one for the last centimetres), {name}, horizon {HORIZON} steps "
        f"(4 s), policy search of at most {POLICY_MAX_ITER} L-BFGS-B iterations, one random "
        f"trial then at most {MAX_TRIALS} learned trials ({MAX_TRIALS + 1} in all; a run "
        "stops at its first success); trial 0 is the random one.  The block "
        f"ended a trial in the hole in {n_hole} of {len(seeds)} seeds; in {n_ok} of "
        f"{len(seeds)} it also came to rest within 2 cm of the target (the environment's "
        "success).  The hole is 12 cm wide and the block 5 cm, so a block resting against "
        "the hole's far side is 3.5 cm from the target.  "
        f"{time.perf_counter() - t_all:.0f} s in all.\n\n"
        + "\n".join(table)
        + f"\n\n![first and last learned trial of seed {shown_seed}, the one that needed the most trials]({stem}.png)"
    )
    return Section(md, results)


@experiment("pilco-arm", "PILCO on the arm: the block into the hole from scratch", order=80)
def run(out: Path) -> Section:
    return arm_table("rbf", out, "pilco_arm")


@experiment(
    "pilco-arm-linear",
    "PILCO on the arm with the squashed linear policy (for comparison)",
    order=80,
)
def run_linear(out: Path) -> Section:
    return arm_table("linear", out, "pilco_arm_linear")


# The settings compared by ``pilco-arm-settings``: (centres, L-BFGS-B iterations, seeds).  The
# chosen one (N_CENTRES, POLICY_MAX_ITER over SEEDS) is the ``pilco-arm`` experiment itself.
SETTINGS = ((10, 40, SEEDS[:5]), (20, 40, SEEDS))


@experiment(
    "pilco-arm-settings",
    "Why the arm's RBF policy has 20 centres and 80 policy-search iterations",
    order=80,
)
def run_settings(out: Path) -> Section:
    table = [
        "| centres | L-BFGS-B iterations | seeds | at rest on the target | ended in the hole | "
        "stuck against the far side (final distance >= 3 cm) | first success per seed | wall time (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    results = {}
    for n_centres, max_iter, seeds in SETTINGS:
        t0 = time.perf_counter()
        found = map_seeds(
            arm_run, seeds, desc=f"{n_centres} centres", n_centres=n_centres, max_iter=max_iter
        )
        runs = {
            seed: {k: v for k, v in r.items() if k != "history"}
            for seed, r in zip(seeds, found, strict=True)
        }
        ok = sum(r["first_success"] is not None for r in runs.values())
        hole = sum(r["first_in_hole"] is not None for r in runs.values())
        stuck = [
            s for s, r in runs.items() if r["first_success"] is None and r["final_distance"] >= 0.03
        ]
        trials = ", ".join(
            "-" if r["first_success"] is None else str(r["first_success"]) for r in runs.values()
        )
        table.append(
            f"| {n_centres} | {max_iter} | {seeds[0]}-{seeds[-1]} | {ok}/{len(seeds)} | "
            f"{hole}/{len(seeds)} | {', '.join(f'seed {s}' for s in stuck) or 'none'} | {trials} "
            f"| {time.perf_counter() - t0:.0f} |"
        )
        results[f"{n_centres} centres, {max_iter} iterations"] = {
            f"seed {s}": {k: v for k, v in r.items() if k != "rows"} for s, r in runs.items()
        }
    md = (
        "The ``pilco-arm`` experiment (same cost, horizon, trials and stopping rule) with "
        "smaller settings of its RBF policy and policy search; the chosen setting, "
        f"{N_CENTRES} centres and {POLICY_MAX_ITER} iterations over seeds "
        f"{SEEDS[0]}-{SEEDS[-1]}, is ``pilco-arm`` itself.  A seed that fails ends against "
        "the hole's far side, a local optimum of the policy search: with the same model and "
        "policy, the longer search gets it off the wall.\n\n" + "\n".join(table)
    )
    return Section(md, results)
