"""Run one seed set of a swing-up benchmark and print its table (no report, no figures).

    python tools/run_seed_set.py pendulum evaluation --jobs 2 --out runs/pendulum_eval
    python tools/run_seed_set.py cartpole evaluation --seeds 1000 1001 1002 --jobs 2 --out DIR
    python tools/run_seed_set.py pendulum evaluation --set n_restarts=1 --out runs/restarts

The ``reproduce`` experiments ``pendulum-swingup`` and ``cartpole-swingup`` run both sets of
the evaluation protocol (``pegtutor.experiments.swing_up``); this runs one of them (or some of
its seeds) with the same :func:`~pegtutor.experiments.swing_up.run_one`, writes each seed's row
to ``OUT/seed_<seed>.json`` as it finishes, and prints the summary and, for every seed that
did not succeed, the cause :func:`pegtutor.pilco.diagnose` names.  A seed whose JSON is already
in ``OUT`` is read back instead of run again, so a stopped run goes on where it stopped.

``--set NAME=VALUE`` (repeatable; VALUE read as JSON) replaces one of the benchmark's PILCO
settings for a trial of a remedy (``n_restarts=1``, ``max_iter=150``): the settings used are
written beside the rows (``OUT/settings.json``), and a folder holding rows made with other
settings is refused, so rows of two set-ups are never mixed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pegtutor.benchmarks import cartpole_swingup, pendulum_swingup
from pegtutor.experiments.swing_up import (
    DEVELOPMENT_SEEDS,
    EVALUATION_SEEDS,
    run_one,
    seed_writer,
    summarise,
)
from pegtutor.parallel import map_seeds
from pegtutor.storage import read_json, write_json


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("benchmark", choices=["pendulum", "cartpole"])
    p.add_argument("seed_set", choices=["evaluation", "development"])
    p.add_argument("--seeds", type=int, nargs="+", help="only these seeds of the set")
    p.add_argument("--jobs", type=int, default=-1)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    a = p.parse_args()
    overrides = {}
    for item in a.set:
        name, eq, value = item.partition("=")
        if not eq or not name.isidentifier():
            p.error(f"--set wants NAME=VALUE, got {item!r}")
        try:
            overrides[name] = json.loads(value)
        except json.JSONDecodeError:
            p.error(f"--set {name}: {value!r} is not a JSON value (a number, true, a list ...)")
    a.out.mkdir(parents=True, exist_ok=True)
    settings_file = a.out / "settings.json"
    if settings_file.exists():
        before = read_json(settings_file)
        if before != overrides:
            p.error(f"{a.out} holds rows made with settings {before}, not {overrides}")
    else:
        write_json(settings_file, overrides)
    seeds = EVALUATION_SEEDS if a.seed_set == "evaluation" else DEVELOPMENT_SEEDS
    if a.seeds:
        unknown = sorted(set(a.seeds) - set(seeds))
        if unknown:
            p.error(f"seeds {unknown} are not {a.seed_set} seeds ({seeds[0]}-{seeds[-1]})")
        seeds = tuple(a.seeds)
    done = {
        s: read_json(a.out / f"seed_{s}.json") for s in seeds if (a.out / f"seed_{s}.json").exists()
    }
    todo = [s for s in seeds if s not in done]
    if todo:
        rows = map_seeds(
            run_one,
            todo,
            n_jobs=a.jobs,
            desc=f"{a.benchmark} {a.seed_set}",
            on_result=seed_writer(a.out),
            benchmark=a.benchmark,
            **overrides,
        )
        done.update(zip(todo, rows, strict=True))
    rows = [done[s] for s in seeds]
    b = {"pendulum": pendulum_swingup, "cartpole": cartpole_swingup}[a.benchmark]()
    s = summarise(rows, b.n_trials)
    print(json.dumps(s, indent=1))
    print("| seed | first success (trial) | experience, s | last real cost | wall s | cause |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        cause = (r.get("diagnosis") or {}).get("cause", "-")
        print(
            f"| {r['seed']} | {r['first_success'] or 'none'} | {r['experience_s'] or '-'} | "
            f"{r['real_costs'][-1]:.1f} | {r['wall_s']:.0f} | {cause} |"
        )
    for r in rows:
        if r.get("diagnosis"):
            print(f"seed {r['seed']}: {r['diagnosis']['reason']}")


if __name__ == "__main__":
    main()
