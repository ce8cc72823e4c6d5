"""Experiments ``pendulum-swingup`` and ``cartpole-swingup``: the classic PILCO benchmarks.

Each runs :mod:`pegtutor.benchmarks`' benchmark for every seed of two sets (one random trial,
then at most ``n_trials`` learned ones, stopping once a trial has passed
:attr:`Benchmark.solved` and, where the benchmark has one, a trial has passed the test of the
paper it is compared with, :attr:`Benchmark.solved_as_published`) and reports, per set: how
many succeeded, the trials and the seconds of experience to the first success (the random
trial included), the success rate after each number of trials, the wall time per iteration
(fit the GP, search the policy, run the trial), how many seeds passed the paper's test, and
for each seed that failed the cause :func:`pegtutor.pilco.diagnose` names.

The evaluation protocol.  :data:`DEVELOPMENT_SEEDS` (0-9) are the seeds the benchmarks'
settings were chosen on, and settings may go on being chosen on them; :data:`EVALUATION_SEEDS`
(1000-1019) are never used to choose a setting.  The report's headline figures (the count of
successes and the summary table) are the evaluation seeds'; the development seeds' are set
beside them, labelled "development seeds (settings were chosen on these)".  A new setting is
adopted only if it raises the success rate on the evaluation seeds.  Each seed's row says
which set it belongs to (``seed_set``).

Beside them the report sets the published figures (:data:`PAPERS`).

One seed is a top-level function, :func:`run_one` (picklable), which the experiment runs in
worker processes through :func:`pegtutor.parallel.map_seeds` (``reproduce --jobs N``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pegtutor.parallel import map_seeds
from pegtutor.reproduce import Section, experiment
from pegtutor.storage import write_json

#: The seeds the benchmarks' settings were chosen on (and may be chosen on).
DEVELOPMENT_SEEDS = tuple(range(10))
#: The seeds the headline figures are measured on: never used to choose a setting.
EVALUATION_SEEDS = tuple(range(1000, 1020))
#: How the report labels the development seeds wherever it quotes them.
DEVELOPMENT_LABEL = "development seeds (settings were chosen on these)"


def seed_set(seed: int) -> str | None:
    """``"evaluation"`` or ``"development"``: the set of the protocol ``seed`` belongs to (None
    for a seed in neither)."""
    if seed in EVALUATION_SEEDS:
        return "evaluation"
    return "development" if seed in DEVELOPMENT_SEEDS else None


def run_one(
    seed: int,
    benchmark: str = "pendulum",
    n_trials: int | None = None,
    benchmark_kwargs: dict | None = None,
    **overrides,
) -> dict:
    """One seed of a benchmark: PILCO until the first success or ``n_trials`` learned trials.

    ``benchmark_kwargs`` go to the benchmark's function (e.g. ``{"policy": "gp-mean"}`` for
    :func:`pegtutor.benchmarks.cartpole_swingup`); ``overrides`` replace entries of its
    ``pilco_kwargs`` (e.g. ``max_iter``).
    Returns a JSON-ready dict: ``seed``, ``benchmark``, ``real_costs`` and ``seconds`` (per
    trial, the random one first), ``solved`` (per trial), ``first_success`` (the number of
    trials, the random one included, up to and including the first success; None if none),
    ``experience_s`` (their seconds of interaction), ``wall_s`` (the whole run), and by the
    paper's test (:attr:`Benchmark.solved_as_published`; None where the benchmark has none)
    ``solved_as_published`` (per trial) and ``first_success_as_published``, ``seed_set``
    (:func:`seed_set`) and ``diagnosis``: for a seed that did not succeed, why its last
    learned trial failed (:meth:`pegtutor.pilco.Diagnosis.as_dict`: ``cause``, ``reason`` and
    the figures), None for a seed that succeeded or ran no learned trial.  The run goes on
    until it has passed both tests (each in some trial, not necessarily the same one) or spent
    the budget; the trials before a success do not depend on when the run stops.
    """
    from pegtutor.benchmarks import cartpole_swingup, pendulum_swingup
    from pegtutor.pilco import PILCO, diagnose

    make = {"pendulum": pendulum_swingup, "cartpole": cartpole_swingup}[benchmark]
    b = make(**(benchmark_kwargs or {}))
    n_trials = b.n_trials if n_trials is None else int(n_trials)
    kwargs = {**b.pilco_kwargs, "progress": False, **overrides}
    t0 = time.perf_counter()
    agent = PILCO(b.make_env(seed), b.make_policy(seed), b.cost, b.horizon, seed=seed, **kwargs)
    graded = b.solved_as_published is not None
    agent.run(0)  # the random trial(s)
    solved = [bool(b.solved(agent))] * len(agent.history)
    as_published = [graded and bool(b.solved_as_published(agent))] * len(agent.history)
    for _ in range(n_trials):  # the learned trials
        if any(solved) and (any(as_published) or not graded):
            break
        agent.run(1)
        solved.append(bool(b.solved(agent)))
        as_published.append(graded and bool(b.solved_as_published(agent)))
    first = next((i + 1 for i, s in enumerate(solved) if s), None)
    steps = [len(r.states) - 1 for r in agent.history]
    learned = any(r.kind != "random" for r in agent.history)
    diagnosis = None
    if first is None and learned and b.goal_error is not None:
        diagnosis = diagnose(agent.history, b.goal_error, b.hold_steps).as_dict()
    return {
        "seed": int(seed),
        "seed_set": seed_set(seed),
        "benchmark": benchmark,
        "real_costs": [r.real_cost for r in agent.history],
        "seconds": [r.seconds for r in agent.history],
        "solved": solved,
        "first_success": first,
        "experience_s": None if first is None else float(np.sum(steps[:first]) * b.dt),
        "wall_s": time.perf_counter() - t0,
        "solved_as_published": as_published if graded else None,
        "first_success_as_published": next((i + 1 for i, s in enumerate(as_published) if s), None),
        "diagnosis": diagnosis,
    }


def seed_writer(folder: Path):
    """A :func:`pegtutor.parallel.map_seeds` ``on_result`` that writes each finished seed's
    row to ``folder/seed_<seed>.json`` (atomically, :func:`pegtutor.storage.write_json`)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)

    def write(seed, row: dict) -> None:
        write_json(folder / f"seed_{seed}.json", row, indent=1)

    return write


def summarise(rows: list[dict], n_trials: int) -> dict:
    """Success count, trials and experience to the first success (median, max), success rate
    after each number of learned trials, and the wall time per learned iteration; by the
    paper's test, where the rows have one, the seeds that passed it in a trial they ran and
    the median of the trials to that (None otherwise)."""
    ok = [r for r in rows if r["first_success"] is not None]
    graded = [r for r in rows if r.get("solved_as_published") is not None]
    passed = [k for r in graded if (k := r["first_success_as_published"]) is not None]
    it = [s for r in rows for s in r["seconds"][1:]]
    rate = [
        float(
            np.mean([r["first_success"] is not None and r["first_success"] <= k + 1 for r in rows])
        )
        for k in range(1, n_trials + 1)
    ]
    return {
        "seeds": len(rows),
        "succeeded": len(ok),
        "trials_median": None if not ok else float(np.median([r["first_success"] for r in ok])),
        "trials_max": None if not ok else int(max(r["first_success"] for r in ok)),
        "experience_median_s": None
        if not ok
        else float(np.median([r["experience_s"] for r in ok])),
        "experience_max_s": None if not ok else float(max(r["experience_s"] for r in ok)),
        "success_rate_after": rate,
        "iteration_s_median": None if not it else float(np.median(it)),
        "iteration_s_max": None if not it else float(max(it)),
        "succeeded_as_published": len(passed) if graded else None,
        "trials_as_published_median": float(np.median(passed)) if passed else None,
    }


#: The published figures set beside ours, per benchmark: (what, figure, source).  Checked
#: against the papers' text (quoted in ``notebooks/references.md``); where a paper does not give a
#: figure, the row says so rather than guess.
PAPERS = {
    "cartpole": [
        (
            "experience to learn the swing-up and balance",
            "17.5 s, 'in only a handful of trials' (the real cart-pole)",
            "Deisenroth & Rasmussen, ICML 2011, Sec. 3.1 and Fig. 3",
        ),
        (
            "trials and experience",
            "<= 10 trials, about 20 s",
            "Deisenroth & Rasmussen, ICML 2011, Table 1",
        ),
        (
            "success rate over 10 runs",
            "about 90 % after 5 trials (4 learned), PILCO as the baseline",
            "Kamthe & Deisenroth, AISTATS 2018, Sec. 5 ('PILCO needs two additional trials' "
            "beyond the 3 of their method)",
        ),
    ],
    "pendulum": [
        (
            "pendulum swing-up",
            "no figure: ICML 2011 has no pendulum experiment; the TPAMI 2015 text could not be "
            "checked here",
            "Deisenroth & Rasmussen, ICML 2011; Deisenroth, Fox & Rasmussen, TPAMI 2015",
        ),
    ],
}


def _span(seeds) -> str:
    """``seeds`` in words: ``1000-1019`` for a run of consecutive ones."""
    seeds = list(seeds)
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def _section(
    benchmark: str,
    out: Path,
    evaluation=EVALUATION_SEEDS,
    development=DEVELOPMENT_SEEDS,
) -> Section:
    from pegtutor.benchmarks import cartpole_swingup, pendulum_swingup

    b = {"pendulum": pendulum_swingup, "cartpole": cartpole_swingup}[benchmark]()
    # both sets in one pass: one worker process a seed (reproduce --jobs), merged in seed order;
    # each seed's row is also written as it finishes (a run of an hour that is stopped keeps
    # the seeds it did)
    rows = map_seeds(
        run_one,
        [*evaluation, *development],
        desc=f"{benchmark}-swingup",
        on_result=seed_writer(out / f"{benchmark}_swingup_seeds"),
        benchmark=benchmark,
    )
    write_json(out / f"{benchmark}_swingup.json", rows, indent=1)
    ev, dev = rows[: len(evaluation)], rows[len(evaluation) :]
    s, d = summarise(ev, b.n_trials), summarise(dev, b.n_trials)
    trial_s = b.horizon * b.dt
    lines = [
        f"{benchmark} swing-up (one random trial, then at most {b.n_trials} learned ones of "
        f"{trial_s:.0f} s each) over the {s['seeds']} evaluation seeds ({_span(evaluation)}, "
        f"never used to choose a setting): **{s['succeeded']} of {s['seeds']} succeeded**.  "
        f"Beside them, the {d['seeds']} {DEVELOPMENT_LABEL}, seeds {_span(development)}: "
        f"{d['succeeded']} of {d['seeds']} succeeded.",
        "",
        f"| | evaluation seeds: median | max | {DEVELOPMENT_LABEL}: median | max |",
        "|---|---|---|---|---|",
        f"| trials to the first success (the random one included) | {s['trials_median']} | "
        f"{s['trials_max']} | {d['trials_median']} | {d['trials_max']} |",
        f"| experience to the first success, s | {s['experience_median_s']} | "
        f"{s['experience_max_s']} | {d['experience_median_s']} | {d['experience_max_s']} |",
        f"| wall time of a learned iteration, s | {_r(s['iteration_s_median'])} | "
        f"{_r(s['iteration_s_max'])} | {_r(d['iteration_s_median'])} | "
        f"{_r(d['iteration_s_max'])} |",
        "",
        "Success rate after k learned trials, evaluation seeds: "
        + _rates(s)
        + f"; {DEVELOPMENT_LABEL}: "
        + _rates(d)
        + ".",
        "",
    ]
    if s["succeeded_as_published"] is not None:
        lines += [
            f"By the test of the paper quoted below ({b.published_test}), "
            f"**{s['succeeded_as_published']} of {s['seeds']} evaluation seeds** passed in a "
            f"trial they ran (a median of {s['trials_as_published_median']} trials, the random "
            f"one included); {d['succeeded_as_published']} of {d['seeds']} {DEVELOPMENT_LABEL} "
            f"(a median of {d['trials_as_published_median']}). A run goes on until it has "
            "passed both tests or spent its budget.",
            "",
        ]
    lines += [
        f"Seed by seed, the evaluation seeds first, then the {DEVELOPMENT_LABEL}:",
        "",
        "| seeds | seed | first success (trial) | experience, s | by the paper's test (trial) | "
        "last trial's real cost | cause | wall time, s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        graded = r.get("solved_as_published") is not None
        lines.append(
            f"| {r['seed_set']} | {r['seed']} | {r['first_success'] or 'none'} | "
            f"{r['experience_s'] or '-'} | "
            f"{(r['first_success_as_published'] or 'none') if graded else '-'} | "
            f"{r['real_costs'][-1]:.1f} | {_cause(r)} | {r['wall_s']:.0f} |"
        )
    failed = [r for r in rows if r.get("diagnosis")]
    if failed:
        lines += ["", "Why the seeds that failed did (`pegtutor.pilco.diagnose`):", ""]
        lines += [f"- {r['seed_set']} seed {r['seed']}: {r['diagnosis']['reason']}" for r in failed]
    lines += ["", "Published figures beside these:", "", "| | figure | source |", "|---|---|---|"]
    lines += [f"| {what} | {fig} | {src} |" for what, fig, src in PAPERS[benchmark]]
    return Section("\n".join(lines), {"evaluation": s, "development": d})


def _rates(s: dict) -> str:
    return ", ".join(f"{k + 1}: {r:.0%}" for k, r in enumerate(s["success_rate_after"]))


def _cause(row: dict) -> str:
    """The per-seed table's cause: the diagnosis of a seed that failed, "-" otherwise."""
    return row["diagnosis"]["cause"] if row.get("diagnosis") else "-"


def _r(v):
    return None if v is None else round(v, 1)


@experiment("pendulum-swingup", "PILCO swings up Gymnasium's Pendulum-v1", order=95)
def run_pendulum(out: Path) -> Section:
    return _section("pendulum", out)


@experiment(
    "cartpole-swingup", "PILCO swings up the cart-pole of Deisenroth's PILCO code", order=96
)
def run_cartpole(out: Path) -> Section:
    return _section("cartpole", out)
