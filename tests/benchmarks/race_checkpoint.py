"""Two writers on one PILCO checkpoint folder, killed at random instants (pegtutor.pilco.checkpoint).

    python tests/benchmarks/race_checkpoint.py                  # 16 folders, about 3 minutes
    python tests/benchmarks/race_checkpoint.py --folders 4 --kills 3

The race of issue 38: a run and a resumed copy of it save in turn to one folder.  For each
folder a short puck run is started (one trial, committed), then two writer processes each loop
``PILCO.load`` -> one more trial -> save -> release the folder; a writer that finds the folder
locked (:class:`FolderLockedError`) or changed under it (:class:`FolderChangedError`) loads it
again.  After each save returns, the writer appends the committed trial count to its log
(fsync-ed).  The parent SIGKILLs one writer at a random instant and starts a new one in its
place (a resumed copy), ``--kills`` times per folder, then kills both and loads the folder.

Printed: folders left unloadable (must be 0), trials lost (the largest count a writer saw
committed minus the count the folder loads with; must be 0: only the step in progress may be
lost), saves refused (locked / changed), locks taken over from a killed writer, and the trials
committed.  Before the folder trusted its manifest and took a lock, 6 of 16 folders were
left unloadable.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def make_env():
    from pegtutor.puck import PuckEnv

    return PuckEnv(max_steps=8)


def start_run(folder: Path) -> None:
    from pegtutor.costs import SaturatingCost
    from pegtutor.pilco import PILCO
    from pegtutor.policies import LinearPolicy

    env = make_env()
    agent = PILCO(
        env,
        LinearPolicy.zeros(4, 2, u_max=1.0),
        SaturatingCost(env.target, 0.3),
        horizon=8,
        seed=3,
        save_dir=folder,
        progress=False,
    )
    agent.run(0)
    agent.close()


def writer(folder: Path, log: Path, seed: int) -> None:
    """Load, add one random trial, save, release; forever (until killed)."""
    from pegtutor.pilco import PILCO
    from pegtutor.pilco.checkpoint import FolderChangedError, FolderLockedError
    from pegtutor.storage import DamagedFileError

    rng = np.random.default_rng(seed)

    def note(line: str) -> None:
        with open(log, "a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())

    note("ready")
    while True:
        try:  # read without the lock: the other writer may commit meanwhile
            agent = PILCO.load(folder, env=make_env(), progress=False)
        except DamagedFileError:
            note("reread")
            continue
        agent.n_random_trials = len(agent.history) + 1
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                agent.run(0)  # one more random trial, saved (save_dir is the folder)
            if any("took over the lock" in str(w.message) for w in caught):
                note("takeover")
            note(f"committed {len(agent.history)}")
        except FolderLockedError:
            note("locked")
            time.sleep(rng.uniform(0, 0.05))
        except FolderChangedError:
            note("changed")
        agent.close()


def spawn(folder: Path, log: Path, seed: int) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, __file__, "--writer", str(folder), str(log), str(seed)],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )


def race(folder: Path, kills: int, delay: float, rng: np.random.Generator) -> dict:
    from pegtutor.pilco import PILCO

    folder.mkdir(parents=True)
    start_run(folder)
    logs = [folder.parent / f"{folder.name}.log{i}" for i in range(2)]
    procs = [spawn(folder, logs[i], int(rng.integers(1 << 30))) for i in range(2)]
    spawned = [1, 1]

    def wait_ready() -> None:  # the kill's instant is drawn once both writers run
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 120:
            ready = [log.read_text().count("ready") if log.exists() else 0 for log in logs]
            if ready == spawned:
                return
            time.sleep(0.02)

    for _ in range(kills):
        wait_ready()
        time.sleep(rng.uniform(0.0, delay))
        i = int(rng.integers(2))
        procs[i].send_signal(signal.SIGKILL)
        procs[i].wait()
        procs[i] = spawn(folder, logs[i], int(rng.integers(1 << 30)))
        spawned[i] += 1
    wait_ready()
    time.sleep(rng.uniform(0.0, delay))
    for p in procs:
        p.send_signal(signal.SIGKILL)
        p.wait()
    lines = [ln for log in logs if log.exists() for ln in log.read_text().split("\n") if ln]
    seen = max([1] + [int(ln.split()[1]) for ln in lines if ln.startswith("committed")])
    out = {
        "unloadable": 0,
        "lost": 0,
        "committed": sum(ln.startswith("committed") for ln in lines),
        "locked": lines.count("locked"),
        "changed": lines.count("changed"),
        "takeovers": lines.count("takeover"),
    }
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            n = len(PILCO.load(folder, progress=False).history)
        out["lost"] = max(0, seen - n)
    except ValueError as err:  # DamagedFileError
        print(f"  {folder.name}: unloadable: {err}")
        out["unloadable"] = 1
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folders", type=int, default=16)
    parser.add_argument("--kills", type=int, default=6, help="kills per folder")
    parser.add_argument("--delay", type=float, default=1.5, help="the kill comes within s")
    parser.add_argument("--seed", type=int, default=38)
    parser.add_argument("--writer", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.writer:
        writer(Path(args.writer[0]), Path(args.writer[1]), int(args.writer[2]))
        return
    rng = np.random.default_rng(args.seed)
    total: dict[str, int] = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.folders):
            figures = race(Path(tmp) / f"run{k:02d}", args.kills, args.delay, rng)
            for key, v in figures.items():
                total[key] = total.get(key, 0) + v
    print(
        f"{args.folders} folders, two writers each, {args.kills} kills per folder "
        f"({time.perf_counter() - t0:.0f} s):"
    )
    print(f"  folders left unloadable: {total['unloadable']} (must be 0)")
    print(f"  trials lost:             {total['lost']} (must be 0)")
    print(f"  saves committed:         {total['committed']}")
    print(f"  saves refused:           {total['locked']} locked, {total['changed']} changed")
    print(f"  locks taken over from a killed writer: {total['takeovers']}")


if __name__ == "__main__":
    main()
