"""Cost of a PILCO checkpoint as the run grows (pegtutor.pilco.checkpoint).

    python tests/benchmarks/bench_checkpoint.py            # about 20 s
    python tests/benchmarks/bench_checkpoint.py --quick    # up to 50 trials

A PILCO run on the puck (40-step trials, random commands: no GP, so only the data grow) is
saved after every trial.  Printed: the median time of one save (a new trial file, the
manifest, fsyncs) and the bytes it writes, at several run lengths; and the baseline measured
in the same run, a save that rewrites the whole run into one file (all data and history, the
way ``PILCO.save`` worked before the checkpoint format), written atomically too.
"""

from __future__ import annotations

import argparse
import io
import json
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from pegtutor.costs import SaturatingCost
from pegtutor.pilco import PILCO
from pegtutor.policies import LinearPolicy
from pegtutor.puck import PuckEnv
from pegtutor.storage import atomic_write


def whole_run_save(agent: PILCO, folder: Path) -> int:
    buf = io.BytesIO()
    np.savez(buf, X=agent.X, Y=agent.Y, trial_of=agent.trial_of)
    state = json.dumps({"history": [asdict(r) for r in agent.history]}).encode()
    atomic_write(folder / "data.npz", buf.getvalue())
    atomic_write(folder / "state.json", state)
    return len(buf.getvalue()) + len(state)


def folder_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.iterdir())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    marks = (1, 10, 50) if args.quick else (1, 10, 50, 200)
    env = PuckEnv()
    with tempfile.TemporaryDirectory() as tmp:
        folder, old = Path(tmp) / "run", Path(tmp) / "old"
        old.mkdir()
        agent = PILCO(
            env,
            LinearPolicy.zeros(4, 2, u_max=1.0),
            SaturatingCost(env.target, 0.25),
            horizon=40,
            n_random_trials=1,
            progress=False,
        )
        print(
            f"{'trials':>6s} {'save (ms)':>10s} {'bytes':>8s} {'whole-run (ms)':>15s} {'bytes':>9s}"
        )
        for n in range(1, max(marks) + 1):
            agent.n_random_trials = n
            agent.run(0)  # one more random trial, not saved yet
            if n not in marks:
                agent.save(folder)
                continue
            before = folder_bytes(folder) if folder.exists() else 0
            times = []
            t0 = time.perf_counter()
            agent.save(folder)
            times.append(time.perf_counter() - t0)
            written = folder_bytes(folder) - before + len((folder / "manifest.json").read_bytes())
            for _ in range(4):  # re-saves of the same state: only the manifest is rewritten
                t0 = time.perf_counter()
                agent.save(folder)
                times.append(time.perf_counter() - t0)
            old_times = []
            for _ in range(5):
                t0 = time.perf_counter()
                old_bytes = whole_run_save(agent, old)
                old_times.append(time.perf_counter() - t0)
            print(
                f"{n:6d} {1000 * times[0]:10.1f} {written:8d} "
                f"{1000 * np.median(old_times):15.1f} {old_bytes:9d}"
            )


if __name__ == "__main__":
    main()
