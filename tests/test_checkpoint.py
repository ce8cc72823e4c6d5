"""PILCO checkpoints (pegtutor.pilco.checkpoint): killed at random instants, they still load and resume.

The kill test forks a child that resumes (or starts) a small PILCO run on the puck, saving
after every trial, and SIGKILLs it by PID after a random delay; the parent then loads the
folder and compares it with an uninterrupted run computed in memory (no saving at all).
"""

from __future__ import annotations

import json
import os
import signal
import time
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import pytest

from pegtutor.costs import SaturatingCost
from pegtutor.pilco import PILCO
from pegtutor.pilco.checkpoint import MANIFEST
from pegtutor.policies import LinearPolicy
from pegtutor.puck import PuckEnv
from pegtutor.storage import DamagedFileError

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the kill test forks")


@dataclass(frozen=True)
class Config:
    n_random: int
    n_policy: int
    # the kill comes after U(0, delay * T) seconds, T the time of a whole run on this machine
    # (measured in the test), so the number of kills does not depend on the machine's speed
    delay: float


SAVES = Config(n_random=25, n_policy=0, delay=0.3)  # short trials: the time is in saving
SEARCH = Config(n_random=2, n_policy=3, delay=0.6)  # policy search, GP fits and GP files


def make_env() -> PuckEnv:
    return PuckEnv(max_steps=8)


def make_agent(cfg: Config, save_dir=None, **kwargs) -> PILCO:
    env = make_env()
    return PILCO(
        env,
        LinearPolicy.zeros(4, 2, u_max=1.0),
        SaturatingCost(env.target, 0.3),
        horizon=8,
        n_random_trials=cfg.n_random,
        max_iter=3,
        n_restarts=0,
        gp_n_restarts=0,
        max_data=24,
        seed=3,
        save_dir=save_dir,
        progress=False,
        **kwargs,
    )


def resume_or_start(cfg: Config, folder) -> PILCO:
    if (folder / MANIFEST).exists():
        return PILCO.load(folder, env=make_env(), progress=False)
    return make_agent(cfg, save_dir=folder)


def finish(agent: PILCO, cfg: Config) -> PILCO:
    agent.run(cfg.n_policy - sum(r.kind == "policy" for r in agent.history))
    return agent


def reference(cfg: Config) -> tuple[PILCO, list[np.ndarray]]:
    """The uninterrupted run, never saved, and the policy parameters after each trial."""
    agent = make_agent(cfg)
    agent.run(0)
    params = [agent.policy.params.copy()] * len(agent.history)
    for _ in range(cfg.n_policy):
        agent.run(1)
        params.append(agent.policy.params.copy())
    return agent, params


def records(agent: PILCO) -> list[dict]:
    return [{k: v for k, v in asdict(r).items() if k != "seconds"} for r in agent.history]


def same_as_reference_prefix(agent: PILCO, ref: PILCO, params: list[np.ndarray]) -> bool:
    n = len(agent.history)
    rows = ref.trial_of < n
    return (
        n >= 1
        and records(agent) == records(ref)[:n]
        and np.array_equal(agent.X, ref.X[rows])
        and np.array_equal(agent.Y, ref.Y[rows])
        and np.array_equal(agent.trial_of, ref.trial_of[rows])
        and np.array_equal(agent.m0, ref.m0)
        and np.array_equal(agent.policy.params, params[n - 1])
    )


def kill_rounds(cfg: Config, tmp_path, rng, min_kills: int = 0, max_rounds: int = 1) -> dict:
    """Rounds of kill-and-resume until a run completes, repeated (on fresh folders) until
    ``min_kills`` kills or ``max_rounds`` rounds."""
    ref, params = reference(cfg)
    total = cfg.n_random + cfg.n_policy
    t0 = time.perf_counter()  # one whole run with its saves, uninterrupted: the time scale
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        finish(make_agent(cfg, save_dir=tmp_path / "timing"), cfg)
    max_delay = cfg.delay * (time.perf_counter() - t0)
    figures = dict(kills=0, empty=0, loaded=0, consistent=0, mid_save=0, resumed_equal=0, rounds=0)
    for r in range(max_rounds):
        if r and figures["kills"] >= min_kills:
            break
        folder = tmp_path / f"run{r}"
        folder.mkdir(parents=True)
        last, stretch = 0, 1.0  # the delay's range doubles while no trial gets committed
        while True:
            pid = os.fork()
            if pid == 0:  # the child: resume, save after every trial, exit when done
                code = 1
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        finish(resume_or_start(cfg, folder), cfg)
                    code = 0
                finally:
                    os._exit(code)
            time.sleep(rng.uniform(0.0, max_delay * stretch))
            os.kill(pid, signal.SIGKILL)
            _, status = os.waitpid(pid, 0)
            code = os.waitstatus_to_exitcode(status)
            assert code in (0, -signal.SIGKILL), f"the child failed with exit code {code}"
            if code == 0:  # it finished before the kill: the resumed run is complete
                agent = PILCO.load(folder, progress=False)
                assert len(agent.history) == total
                assert same_as_reference_prefix(agent, ref, params)
                figures["resumed_equal"] += 1
                figures["rounds"] += 1
                break
            figures["kills"] += 1
            if not (folder / MANIFEST).exists():
                figures["empty"] += 1  # killed before its first save committed
                stretch = min(2 * stretch, 8.0)
                continue
            agent = PILCO.load(folder, progress=False)
            figures["loaded"] += 1
            manifest = json.loads((folder / MANIFEST).read_text())
            named = {t["file"] for t in manifest["trials"]} | {MANIFEST}
            named |= {manifest["gp"]["file"]} if manifest["gp"] else set()
            figures["mid_save"] += any(p.name not in named for p in folder.iterdir())
            assert len(agent.history) >= last, "a committed trial was lost"
            stretch = 1.0 if len(agent.history) > last else min(2 * stretch, 8.0)
            last = len(agent.history)
            assert same_as_reference_prefix(agent, ref, params)
            figures["consistent"] += 1
    return figures


@pytest.mark.slow
def test_killed_saves_always_load_and_resume_to_the_uninterrupted_run(tmp_path):
    rng = np.random.default_rng(14)
    saves = kill_rounds(SAVES, tmp_path / "saves", rng, min_kills=30, max_rounds=16)
    search = kill_rounds(SEARCH, tmp_path / "search", rng)
    total = {k: saves[k] + search[k] for k in saves}
    print("kill test:", total, "(saves:", saves, "search:", search, ")")
    assert total["kills"] >= 30
    assert total["loaded"] == total["consistent"] == total["kills"] - total["empty"]
    assert total["resumed_equal"] == saves["rounds"] + 1
    assert total["mid_save"] >= 1  # some kills did land inside a save


# -- checks on load -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("saved")
    agent = make_agent(SEARCH, save_dir=folder)
    agent.run(1)
    return folder, agent


def copy_of(saved, tmp_path):
    import shutil

    folder = tmp_path / "copy"
    shutil.copytree(saved[0], folder)
    return folder


def test_a_save_writes_only_the_new_trial(tmp_path):
    agent = make_agent(Config(n_random=1, n_policy=0, delay=0), save_dir=tmp_path)
    agent.run(0)
    first = {p.name: p.stat().st_ino for p in tmp_path.glob("trial_*")}
    agent.n_random_trials = 3
    agent.run(0)
    after = {p.name: p.stat().st_ino for p in tmp_path.glob("trial_*")}
    assert len(first) == 1 and len(after) == 3
    assert all(after[name] == ino for name, ino in first.items())  # never rewritten


def test_loading_gives_back_the_run(saved):
    folder, agent = saved
    again = PILCO.load(folder, env=make_env(), progress=False)
    assert records(again) == records(agent)
    np.testing.assert_array_equal(again.X, agent.X)
    np.testing.assert_array_equal(again.gp.X_, agent.gp.X_)
    np.testing.assert_array_equal(again.policy.params, agent.policy.params)


def test_a_truncated_manifest_is_named(saved, tmp_path):
    folder = copy_of(saved, tmp_path)
    text = (folder / MANIFEST).read_text()
    (folder / MANIFEST).write_text(text[: len(text) // 2])
    with pytest.raises(DamagedFileError, match=r"manifest\.json is damaged: not valid JSON"):
        PILCO.load(folder)


def test_a_changed_trial_file_is_named(saved, tmp_path):
    folder = copy_of(saved, tmp_path)
    trial = sorted(folder.glob("trial_0001_*.npz"))[0]
    data = bytearray(trial.read_bytes())
    data[len(data) // 2] ^= 0xFF
    trial.write_bytes(bytes(data))
    with pytest.raises(DamagedFileError, match=f"{trial.name} is damaged: its checksum"):
        PILCO.load(folder)
    trial.unlink()
    with pytest.raises(DamagedFileError, match=r"trial 1 named by manifest\.json is missing"):
        PILCO.load(folder)


def edit_manifest(folder, change) -> None:
    m = json.loads((folder / MANIFEST).read_text())
    change(m)
    (folder / MANIFEST).write_text(json.dumps(m))


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda m: m["trials"][1].update(rows=m["trials"][1]["rows"] - 1), "X has shape"),
        (lambda m: m["trials"][1]["record"].update(trial=5), "says it is trial 5"),
        (lambda m: m["trials"][0]["record"].pop("kind"), "record is incomplete"),
        (lambda m: m.update(version=1), "format version 1"),
        (lambda m: m["settings"].update(seed=-1), "settings are not valid.*seed"),
        (lambda m: m["settings"].update(colour="red"), "unknown settings"),
        (lambda m: m.update(state_dim=3), "the policy maps R\\^4"),
        (lambda m: m.update(m0=None), "start state and the trials disagree"),
    ],
)
def test_inconsistent_manifests_are_refused(saved, tmp_path, change, message):
    folder = copy_of(saved, tmp_path)
    edit_manifest(folder, change)
    with pytest.raises(DamagedFileError, match=message):
        PILCO.load(folder)


def test_custom_counters_must_be_given_again(tmp_path):
    one = Config(n_random=1, n_policy=0, delay=0)
    make_agent(one, save_dir=tmp_path, collisions=lambda infos: 42).run(0)
    with pytest.warns(UserWarning, match="collisions with a custom function"):
        PILCO.load(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = PILCO.load(tmp_path, collisions=lambda infos: 7)
    again.n_random_trials = 2
    again.env = make_env()
    again.run(0)
    assert [r.collisions for r in again.history] == [42, 7]


def test_an_old_style_folder_is_refused_with_a_reason(tmp_path):
    (tmp_path / "state.json").write_text("{}")
    with pytest.raises(DamagedFileError, match="old-style save"):
        PILCO.load(tmp_path)
    with pytest.raises(FileNotFoundError, match="no PILCO checkpoint"):
        PILCO.load(tmp_path / "nothing")


LOOP_SETTINGS = {"max_iter": 5, "n_restarts": 0, "gp_n_restarts": 0}


def test_a_checkpoint_written_before_the_package_split_still_loads(tmp_path):
    """tests/fixtures/pilco_checkpoint_v2 was written by pegtutor before PILCO became a package
    (format version 2, with the settings' old names maxiter, restarts, gp_restarts): it loads,
    matches a fresh run of the settings it was made with, and resumes into a version-3 save."""
    import shutil
    from pathlib import Path

    from pegtutor.costs import SaturatingCost
    from pegtutor.policies import RBFPolicy

    folder = tmp_path / "old"
    shutil.copytree(Path(__file__).parent / "fixtures" / "pilco_checkpoint_v2", folder)
    old = PILCO.load(folder, PuckEnv(noise_std=0.002), progress=False)
    m0 = np.array([0.2, 0.75, 0.0, 0.0])
    policy = RBFPolicy.random(m0, 0.2, 2, n_basis=3, u_max=1.0, weight_scale=0.3, seed=1)
    fresh = PILCO(
        PuckEnv(noise_std=0.002),
        policy,
        SaturatingCost([0.7, 0.2], width=0.3),
        8,
        seed=1,
        progress=False,
        **LOOP_SETTINGS,
    )
    fresh.run(1)
    assert [r.kind for r in old.history] == ["random", "policy"]
    for a, b in zip(old.history, fresh.history, strict=True):
        assert (a.trial, a.kind, a.success, a.collisions, a.n_data) == (
            b.trial,
            b.kind,
            b.success,
            b.collisions,
            b.n_data,
        )
        np.testing.assert_allclose(a.states, b.states, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(old.policy.params, fresh.policy.params, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(old.gp.lengthscales, fresh.gp.lengthscales, rtol=1e-7)
    np.testing.assert_array_equal(old.X.shape, fresh.X.shape)
    assert (old.max_iter, old.n_restarts, old.gp_n_restarts) == (5, 0, 0)
    old.run(1)  # and it resumes: the new trial is saved beside the old ones
    manifest = json.loads((folder / MANIFEST).read_text())
    assert manifest["version"] == 3 and manifest["settings"]["max_iter"] == 5
    assert len(PILCO.load(folder, progress=False).history) == 3


# -- two writers on one folder --------------------------------------------------------------------
def one_more_trial(agent: PILCO) -> PILCO:
    agent.n_random_trials = len(agent.history) + 1
    agent.run(0)  # one more random trial, saved to save_dir
    return agent


def test_two_writers_on_one_folder_are_refused_and_no_trial_is_lost(tmp_path):
    """The race of issue 38, in one process and in a fixed order: an agent, a second agent on
    the same folder, and a resumed copy of the first, saving in turn.  The second is refused
    while the first holds the folder; the resumed copy takes the folder over and the original
    is refused from then on (locked, then changed under it); every committed trial loads."""
    from pegtutor.pilco.checkpoint import FolderChangedError, FolderLockedError

    one = Config(n_random=1, n_policy=0, delay=0)
    first = make_agent(one, save_dir=tmp_path)
    first.run(0)
    other = make_agent(one, save_dir=tmp_path)
    with pytest.raises(FolderLockedError, match="another agent of this process"):
        other.run(0)
    copy = one_more_trial(PILCO.load(tmp_path, env=make_env(), progress=False))
    with pytest.raises(FolderLockedError):
        one_more_trial(first)
    copy = one_more_trial(copy)
    copy.close()
    with pytest.raises(FolderChangedError, match="3 trials"):
        first.save(tmp_path)  # its record (1 trial) is not the folder's any more
    again = PILCO.load(tmp_path, progress=False)
    assert records(again) == records(copy) and len(again.history) == 3
    np.testing.assert_array_equal(again.X, copy.X)
    # the original, loaded again, goes on from the folder
    resumed = one_more_trial(PILCO.load(tmp_path, env=make_env(), progress=False))
    assert len(PILCO.load(tmp_path, progress=False).history) == 4 == len(resumed.history)


def test_a_load_that_another_writer_commits_during_is_refused_at_its_save(tmp_path, monkeypatch):
    """The kill race's lost trial (CI on 4d1e6c6), in a fixed order: a load reads the manifest,
    and while it reads the trial files another writer commits twice.  The loaded agent holds
    the old trials, so its save must be refused; before, the load took the checksum of the
    manifest by reading it a second time, at its end, so the save matched the newer manifest,
    went through, and committed one trial fewer than the folder held."""
    from pegtutor.pilco import checkpoint
    from pegtutor.pilco.checkpoint import FolderChangedError

    first = make_agent(Config(n_random=1, n_policy=0, delay=0), save_dir=tmp_path)
    first.run(0)
    first.close()
    read_blob = checkpoint._read_blob
    interrupted = []

    def commit_meanwhile(*args):
        if not interrupted:
            interrupted.append(True)
            other = PILCO.load(tmp_path, env=make_env(), progress=False)
            one_more_trial(one_more_trial(other)).close()  # the folder now holds 3 trials
        return read_blob(*args)

    monkeypatch.setattr(checkpoint, "_read_blob", commit_meanwhile)
    stale = PILCO.load(tmp_path, env=make_env(), progress=False)
    monkeypatch.setattr(checkpoint, "_read_blob", read_blob)
    assert interrupted and len(stale.history) == 1
    with pytest.raises(FolderChangedError, match="3 trials"):
        one_more_trial(stale)
    assert len(PILCO.load(tmp_path, progress=False).history) == 3


def test_a_save_checks_the_files_the_folder_holds_not_its_own_record(tmp_path):
    """A trial file deleted or changed behind the agent's back is written again by its next
    save (before, the save trusted its in-memory record and committed a manifest naming a
    missing file)."""
    agent = make_agent(Config(n_random=2, n_policy=0, delay=0), save_dir=tmp_path)
    agent.run(0)
    files = sorted(tmp_path.glob("trial_*.npz"))
    assert len(files) == 2
    files[0].unlink()
    files[1].write_bytes(files[1].read_bytes()[:-1] + b"\0")
    one_more_trial(agent)
    again = PILCO.load(tmp_path, progress=False)
    assert records(again) == records(agent) and len(again.history) == 3


def test_a_writer_in_another_process_is_refused_and_its_lock_taken_over_after_a_kill(tmp_path):
    """A child process holds the folder: the parent's save is refused, naming the child's
    pid; after the child is SIGKILLed, the kernel has dropped its lock and the parent takes it
    over, with a warning, from the child's last committed save."""
    from pegtutor.pilco.checkpoint import FolderLockedError

    one = Config(n_random=1, n_policy=0, delay=0)
    make_agent(one, save_dir=tmp_path).run(0)  # garbage at once: the lock is released
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            held = one_more_trial(PILCO.load(tmp_path, env=make_env(), progress=False))
            os.write(w, b"1")
            time.sleep(60)
            del held
        finally:
            os._exit(0)
    os.close(w)
    try:
        assert os.read(r, 1) == b"1"
        agent = PILCO.load(tmp_path, env=make_env(), progress=False)
        with pytest.raises(FolderLockedError, match=f"pid {pid} on "):
            one_more_trial(agent)
    finally:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        os.close(r)
    agent = PILCO.load(tmp_path, env=make_env(), progress=False)
    assert len(agent.history) == 2
    with pytest.warns(UserWarning, match=f"took over the lock .* from pid {pid}"):
        one_more_trial(agent)
    assert len(PILCO.load(tmp_path, progress=False).history) == 3


@pytest.mark.slow
def test_two_writer_processes_killed_at_random_leave_every_folder_loadable(tmp_path):
    """The kill race of ``tests/benchmarks/race_checkpoint.py``, small: two writer processes
    on one folder, SIGKILLed at random instants; no folder is left unloadable and no trial a
    writer saw committed is lost."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parent / "benchmarks" / "race_checkpoint.py"
    spec = importlib.util.spec_from_file_location("race_checkpoint", path)
    race = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(race)
    rng = np.random.default_rng(5)
    figures = [race.race(tmp_path / f"run{k}", kills=3, delay=1.0, rng=rng) for k in range(2)]
    print("kill race:", figures)
    assert sum(f["unloadable"] for f in figures) == 0
    assert sum(f["lost"] for f in figures) == 0
    assert sum(f["committed"] for f in figures) >= 2  # the writers did save in between
