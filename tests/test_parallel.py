"""pegtutor.parallel: seeds in worker processes give the same numbers, bit for bit, in seed order.

The reference is the plain loop in this process (``n_jobs=1``): every parallel result is
compared with it exactly (``==`` on floats, not a tolerance).  The Dask test starts its own
``LocalCluster`` of two worker processes and needs the ``[distributed]`` extra.
"""

from __future__ import annotations

import json
import sys
import threading
import time

import numpy as np
import pytest

from pegtutor.parallel import (
    DEFAULT_MAX_THREADS,
    SeedFailed,
    configure,
    cpu_count,
    current_jobs,
    current_threads,
    map_seeds,
    thread_limit,
    thread_map,
)
from pegtutor.qlearning import _sweep_run, sweep


def blas_run(seed: int, n: int = 60, delay: float = 0.0) -> dict:
    """A run that uses BLAS (a Cholesky solve of a random SPD system); later seeds finish first."""
    time.sleep(delay * (5 - seed % 5))
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    K = A @ A.T + n * np.eye(n)
    L = np.linalg.cholesky(K)
    x = np.linalg.solve(L.T, np.linalg.solve(L, rng.normal(size=n)))
    return {"seed": seed, "x": x, "logdet": 2 * np.log(np.diag(L)).sum()}


def threads_run(seed: int) -> int:
    """What a run sees as its number of threads for thread_map."""
    return current_threads()


def failing_run(seed: int) -> int:
    if seed == 3:
        raise ArithmeticError("seed three is cursed")
    return seed


def _same(a: list[dict], b: list[dict]) -> None:
    assert [r["seed"] for r in a] == [r["seed"] for r in b]
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ra["x"], rb["x"])  # exact, not approximate
        assert ra["logdet"] == rb["logdet"]


def test_two_workers_give_the_serial_results_in_seed_order():
    seeds = [4, 0, 9, 2, 7, 1]
    serial = [blas_run(s) for s in seeds]  # independent of map_seeds: the plain loop
    _same(map_seeds(blas_run, seeds, n_jobs=1, progress=False), serial)
    # the delays make later seeds finish first: the merge must still follow `seeds`
    _same(map_seeds(blas_run, seeds, n_jobs=2, progress=False, delay=0.05), serial)


@pytest.mark.slow
def test_the_sweep_is_bit_identical_at_two_jobs():
    kwargs = dict(sizes=(10, 12), seeds=range(4), n_episodes=60, alpha=0.5, epsilon=0.1)
    one = sweep(n_jobs=1, **kwargs)
    two = sweep(n_jobs=2, **kwargs)
    assert one.rows == two.rows
    assert [(r["size"], r["seed"]) for r in two.rows] == [
        (n, s) for n in (10, 12) for s in range(4)
    ]


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_each_finished_run_is_handed_over_as_it_finishes(n_jobs, tmp_path):
    """on_result sees every seed once with its own result, in the order the runs finish (at
    two jobs the delays make later seeds finish first); the swing-up experiments' writer then
    leaves one file per finished seed."""
    from pegtutor.experiments.swing_up import seed_writer
    from pegtutor.storage import read_json

    seeds = [4, 0, 3, 1]
    seen = []
    write = seed_writer(tmp_path / "seeds")

    def keep(seed, result):
        seen.append((seed, result))
        write(seed, {"seed": seed, "logdet": result["logdet"]})

    out = map_seeds(blas_run, seeds, n_jobs=n_jobs, progress=False, on_result=keep, delay=0.05)
    assert sorted(s for s, _ in seen) == sorted(seeds)
    for seed, result in seen:
        assert result is out[seeds.index(seed)]
        assert read_json(tmp_path / "seeds" / f"seed_{seed}.json")["logdet"] == result["logdet"]
    if n_jobs == 2:  # seed 4 sleeps least and seed 0 most: 3 (after 4) finishes before 0
        order = [s for s, _ in seen]
        assert order[0] == 4 and order.index(3) < order.index(0)
    else:
        assert [s for s, _ in seen] == seeds
    with pytest.raises(ValueError, match="on_result"):
        map_seeds(blas_run, seeds, progress=False, on_result="print")


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_a_failing_seed_is_named(n_jobs):
    with pytest.raises(SeedFailed, match=r"seed 3 failed: ArithmeticError: seed three") as info:
        map_seeds(failing_run, range(6), n_jobs=n_jobs, progress=False)
    assert info.value.seed == 3


@pytest.mark.slow
def test_reproduce_jobs_2_writes_the_numbers_of_jobs_1(tmp_path):
    """The small experiment qlearning-sweep end to end: results.json equal but for the times."""
    from pegtutor.__main__ import main

    numbers = {}
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}"
        assert (
            main(["reproduce", "--only", "qlearning-sweep", "--jobs", str(jobs), "--out", str(out)])
            == 0
        )
        res = json.loads((out / "results.json").read_text())
        res["qlearning-sweep"].pop("seconds")
        numbers[jobs] = res
    assert numbers[1] == numbers[2]


def test_configure_sets_the_default_and_restores_it():
    assert current_jobs() == 1
    with configure(n_jobs=2):
        assert current_jobs() == 2
    assert current_jobs() == 1


@pytest.mark.parametrize("bad", [0, -2, 1.5, "2", True])
def test_bad_n_jobs_is_refused(bad):
    with pytest.raises(ValueError, match="n_jobs"):
        map_seeds(blas_run, [0], n_jobs=bad)
    with pytest.raises(ValueError, match="n_jobs"):
        with configure(n_jobs=bad):
            pass


def test_bad_fn_and_scheduler_are_refused():
    with pytest.raises(ValueError, match="fn"):
        map_seeds("blas_run", [0])
    with pytest.raises(ValueError, match="scheduler"):
        with configure(scheduler=""):
            pass


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_serial_results():
    distributed = pytest.importorskip("dask.distributed")
    import cloudpickle

    # the workers cannot import this test file: send its functions by value
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    seeds = [3, 1, 4, 0, 2]
    serial = [blas_run(s) for s in seeds]
    tasks = [(10, s) for s in range(3)]
    settings = dict(
        env_kwargs={"scene": None, "moves": 4, "slip": 0.0, "max_steps": None},
        tables={10: (None, None)},
        n_episodes=40,
        alpha=0.5,
        gamma=0.99,
        epsilon=0.1,
    )
    rows = [_sweep_run(t, **settings) for t in tasks]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with configure(scheduler=cluster.scheduler_address):
            workers = distributed.get_client().scheduler_info()["workers"]
            assert len(workers) == 2
            _same(map_seeds(blas_run, seeds, progress=False, delay=0.05), serial)
            assert map_seeds(_sweep_run, tasks, progress=False, **settings) == rows
            with pytest.raises(SeedFailed, match="seed 3 failed") as info:
                map_seeds(failing_run, range(6), progress=False)
            assert info.value.seed == 3
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


# -- threads inside one run ---------------------------------------------------------------------
def test_thread_map_gives_the_loop_results_in_order_from_every_thread():
    """Each call runs once, on one of the threads, and its result lands in its own place."""
    barrier = threading.Barrier(2, timeout=10)  # only passes if two calls run at the same time

    def call(i: int) -> tuple[int, str]:
        if i < 2:
            barrier.wait()
        time.sleep(0.001 * (7 - i))
        return i * i, threading.current_thread().name

    with thread_limit(2):
        out = thread_map(call, range(7))
    assert [v for v, _ in out] == [i * i for i in range(7)]
    names = [name for _, name in out]
    assert names[0::2] == [names[0]] * 4 and names[1::2] == [names[1]] * 3  # shares k, k+2, ...
    assert names[0] == threading.current_thread().name != names[1]


def test_thread_map_with_one_thread_or_inside_a_call_stays_in_the_calling_thread():
    me = threading.current_thread().name
    with thread_limit(1):
        assert thread_map(lambda i: threading.current_thread().name, range(4)) == [me] * 4

    def outer(i: int) -> tuple[int, list[str]]:  # a nested map runs in its caller's thread
        return current_threads(), thread_map(lambda j: threading.current_thread().name, range(3))

    with thread_limit(2):
        inner = thread_map(outer, range(2))
        assert current_threads() == 2  # and outside the map, the setting again
    assert [t for t, _ in inner] == [1, 1]  # inside a share there is one thread
    assert inner[0][1] == [me] * 3  # this thread's share did not queue on the busy pool
    assert len(set(inner[1][1])) == 1 and inner[1][1][0] != me


def test_thread_map_raises_a_calls_error_after_every_share_has_finished():
    finished = []

    def call(i: int) -> int:
        if i == 1:
            raise ArithmeticError("call one is cursed")
        time.sleep(0.05)
        finished.append(i)
        return i

    with thread_limit(2), pytest.raises(ArithmeticError, match="call one"):
        thread_map(call, range(4))
    assert sorted(finished) == [0, 2]  # the other share was done before the error came out


def test_thread_limit_and_pegtutor_threads_set_the_number_and_are_checked(monkeypatch):
    monkeypatch.delenv("PEGTUTOR_THREADS", raising=False)
    default = min(cpu_count(), DEFAULT_MAX_THREADS)
    assert current_threads() == default
    with thread_limit(1):
        assert current_threads() == 1
    assert current_threads() == default
    monkeypatch.setenv("PEGTUTOR_THREADS", "3")
    assert current_threads() == 3
    with thread_limit(2):  # the block wins over the environment
        assert current_threads() == 2
    for bad in ("0", "two", "-1", "1.5"):
        monkeypatch.setenv("PEGTUTOR_THREADS", bad)
        with pytest.raises(ValueError, match="PEGTUTOR_THREADS"):
            current_threads()
    for bad in (0, 1.5, "2", True):
        with pytest.raises(ValueError, match="n_threads"), thread_limit(bad):
            pass


def test_worker_runs_share_the_cores_left_over_by_the_workers():
    assert map_seeds(threads_run, range(2), n_jobs=1, progress=False) == [cpu_count()] * 2
    assert (
        map_seeds(threads_run, range(2), n_jobs=2, progress=False) == [max(1, cpu_count() // 2)] * 2
    )
