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
    saves = kill_rounds(SAVES, tmp_path / "saves", rng, min_kills=30, max_rounds=8)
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
