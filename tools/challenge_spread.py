"""The spread of exercise 11.challenge's outcome over seeds, for the teacher's guide.

    PYTHONPATH=$PWD python tools/challenge_spread.py --seeds 0-9
    PYTHONPATH=$PWD python tools/challenge_spread.py --seeds 0-9 --horizon 40 --n-centres 10 --max-iter 50

Each seed runs :func:`pegtutor.exercises.nb11.challenge_run` (the checker's own run: one random
trial, then up to three learned ones, stopping at the first that holds the pendulum upright for
its last second) and prints one line: seed, learned trials to hold (or "not within 3"), the
real costs, the wall time.  Without options the settings are the reference's
(:data:`pegtutor.exercises.nb11.CHALLENGE_REFERENCE`).
"""

from __future__ import annotations

import argparse

from pegtutor.exercises import nb11


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv: list[str] | None = None) -> None:
    ref = nb11.CHALLENGE_REFERENCE
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,5")
    p.add_argument("--horizon", type=int, default=ref["horizon"])
    p.add_argument("--width", type=float, default=ref["width"])
    p.add_argument("--n-centres", type=int, default=ref["n_centres"])
    p.add_argument("--max-iter", type=int, default=ref["max_iter"])
    a = p.parse_args(argv)
    settings = {
        "horizon": a.horizon,
        "width": a.width,
        "n_centres": a.n_centres,
        "max_iter": a.max_iter,
    }
    print("settings:", settings, flush=True)
    for seed in _seeds(a.seeds):
        r = nb11.challenge_run(settings, seed)
        held = (
            f"after {r['held_after']}" if r["held_after"] else f"not within {nb11.CHALLENGE_BUDGET}"
        )
        costs = ", ".join(f"{c:.1f}" for c in r["real_costs"])
        print(f"seed {seed}: {held}; real costs {costs}; {r['seconds']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
