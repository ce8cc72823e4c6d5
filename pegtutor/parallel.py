"""Independent runs (one per seed) in parallel: joblib on the local cores, Dask on a cluster.

Every experiment of ``python -m pegtutor reproduce`` is a set of independent runs, one per
seed (and setting).  :func:`map_seeds` runs ``fn(seed, **settings)`` for every seed

- in this process (``n_jobs=1``), or in ``n_jobs`` worker processes through joblib's
  ``loky`` backend, or on a Dask distributed cluster through joblib's ``dask`` backend
  (:func:`configure` with a scheduler address; needs the ``[distributed]`` extra);
- with BLAS limited to one thread per run (threadpoolctl), in the parent as in a worker, so a
  run computes the same floating-point operations in the same order wherever it runs;
- with a progress bar (tqdm) over the finished runs;
- and returns the results **in seed order**, whatever order the runs finished in, so the
  numbers are bit-identical for every ``n_jobs`` and scheduler.

A run that raises stops the whole map with a :class:`SeedFailed` that names the seed.

Inside one run, the independent pieces of a long loop (moment matching's output pairs) can
share the cores through threads: :func:`thread_map` runs them on :func:`current_threads`
threads, one per core this process may use (at most four), or ``PEGTUTOR_THREADS`` of them,
or what :func:`thread_limit` sets in its ``with`` block; inside :func:`map_seeds` each run
gets its share of the cores its workers leave.  Each piece writes its own results, so the
numbers do not depend on the number of threads.

``fn`` must be a module-level function (workers import it by name) and its results must
pickle; a "seed" may be any picklable, hashable item (a grid size and a seed, say).  Package
functions that loop over seeds take ``n_jobs=None``, which means "the current setting":
1 by default, what :func:`configure` set inside its ``with`` block (``reproduce --jobs N``).

Used by :func:`pegtutor.qlearning.sweep`, :func:`pegtutor.guidance.compare_inits` and the
PILCO experiments of :mod:`pegtutor.experiments`.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from pegtutor import validation as check

__all__ = [
    "DEFAULT_MAX_THREADS",
    "SeedFailed",
    "check_jobs",
    "configure",
    "cpu_count",
    "current_jobs",
    "current_threads",
    "map_seeds",
    "thread_limit",
    "thread_map",
]

_STATE: dict[str, Any] = {"n_jobs": 1, "scheduler": None}
# n: thread_limit's value (None: see current_threads); the pool, the process that made it, its size
_THREADS: dict[str, Any] = {"n": None, "pool": None, "pid": None, "size": 0}
_POOL_NAME = "pegtutor-thread"
# per thread: True while it runs a share of a thread_map (a nested map then runs in it alone)
_INSIDE = threading.local()


class SeedFailed(RuntimeError):
    """A run of :func:`map_seeds` raised; ``seed`` is the one that failed.

    The worker's exception is chained as ``__cause__`` when it ran in this process; from a
    worker process its type and message are in the text.
    """

    def __init__(self, seed: Any, message: str):
        super().__init__(message)
        self.seed = seed

    def __reduce__(self):  # pickles through worker processes with its seed
        return (type(self), (self.seed, self.args[0]))


def cpu_count() -> int:
    """The number of cores this process may use (the default of ``reproduce --jobs``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def check_jobs(n_jobs: Any, name: str = "n_jobs") -> int:
    """``n_jobs`` as a number of workers (-1: every core); ``ValueError`` naming ``name`` if bad."""
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0 or n_jobs < -1:
        raise ValueError(
            f"{name} must be a positive number of worker processes, or -1 for every core; "
            f"got {n_jobs!r}"
        )
    return cpu_count() if n_jobs == -1 else n_jobs


def current_jobs() -> int:
    """The number of workers ``n_jobs=None`` means now (1 outside :func:`configure`)."""
    return _STATE["n_jobs"]


@contextlib.contextmanager
def configure(n_jobs: int = 1, scheduler: str | None = None) -> Iterator[None]:
    """Inside the ``with`` block, ``n_jobs=None`` means ``n_jobs``, and runs go to ``scheduler``.

    ``scheduler`` is the address of a Dask distributed scheduler (``tcp://host:8786``); the
    block then holds a ``dask.distributed.Client`` connected to it, and every
    :func:`map_seeds` sends its runs there (``n_jobs`` is then ignored: the cluster's
    workers decide).  The cluster's workers need ``pegtutor`` installed, at the same version.
    This is what ``python -m pegtutor reproduce --jobs N --scheduler ADDRESS`` does.
    """
    n_jobs = check_jobs(n_jobs)
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler must be the address of a Dask scheduler, got {scheduler!r}")
    saved = dict(_STATE)
    client = None
    try:
        if scheduler is not None:
            try:
                from dask.distributed import Client
            except ImportError as err:
                raise ImportError(
                    "a Dask scheduler needs the distributed extra: "
                    "pip install 'pegtutor[distributed]' (or -e '.[distributed]' in a checkout)"
                ) from err
            client = Client(scheduler, timeout="30s")
        _STATE.update(n_jobs=n_jobs, scheduler=client)
        yield
    finally:
        _STATE.clear()
        _STATE.update(saved)
        if client is not None:
            client.close()


# -- threads inside one run -------------------------------------------------------------------
#: At most this many threads by default, however many cores: a shared server's learners each
#: get a few, and moment matching's 10 to 21 output pairs gain little from more.
DEFAULT_MAX_THREADS = 4


def current_threads() -> int:
    """The number of threads :func:`thread_map` uses now.

    1 inside a call of :func:`thread_map` (the cores are taken by its shares); else what
    :func:`thread_limit` (or a worker of :func:`map_seeds`) set; else the environment
    variable ``PEGTUTOR_THREADS``; else :func:`cpu_count`, at most ``DEFAULT_MAX_THREADS``.
    """
    if getattr(_INSIDE, "share", False):
        return 1
    if _THREADS["n"] is not None:
        return _THREADS["n"]
    env = os.environ.get("PEGTUTOR_THREADS", "").strip()
    if env:
        if not env.isdigit() or int(env) < 1:
            raise ValueError(f"PEGTUTOR_THREADS must be a positive whole number; got {env!r}")
        return int(env)
    return min(cpu_count(), DEFAULT_MAX_THREADS)


@contextlib.contextmanager
def thread_limit(n_threads: int) -> Iterator[None]:
    """Inside the ``with`` block, :func:`thread_map` uses at most ``n_threads`` threads."""
    n_threads = check.integer("n_threads", n_threads, minimum=1)
    saved = _THREADS["n"]
    _THREADS["n"] = n_threads
    try:
        yield
    finally:
        _THREADS["n"] = saved


def thread_map(fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
    """``[fn(item) for item in items]``, the calls shared among :func:`current_threads` threads.

    Worth it only for calls that spend their time in numpy (which releases the GIL) and write
    nothing another call reads.  Thread ``k`` of ``n`` makes the calls ``k, k + n, ...`` in
    turn, this thread taking the first share; with one thread, one item, or from inside a
    call (in any of the threads: there :func:`current_threads` is 1), they all run in this
    thread.  The results come back in the order of ``items``; an
    exception in a call is raised here, once every share has finished.
    """
    items = list(items)
    n = min(current_threads(), len(items))
    if n <= 1:  # (inside a share current_threads() is 1: no nesting)
        return [fn(item) for item in items]
    from concurrent.futures import ThreadPoolExecutor, wait

    pool = _THREADS["pool"]
    if pool is None or _THREADS["pid"] != os.getpid() or _THREADS["size"] < n - 1:
        # a pool inherited through fork has no threads; a smaller one is replaced
        if pool is not None and _THREADS["pid"] == os.getpid():
            pool.shutdown(wait=False)
        pool = ThreadPoolExecutor(max_workers=n - 1, thread_name_prefix=_POOL_NAME)
        _THREADS.update(pool=pool, pid=os.getpid(), size=n - 1)

    def share(k: int) -> list[Any]:
        _INSIDE.share = True
        try:
            return [fn(item) for item in items[k::n]]
        finally:
            _INSIDE.share = False

    futures = [pool.submit(share, k) for k in range(1, n)]
    try:
        shares = [share(0)]  # this thread takes the first share
    finally:
        wait(futures)  # none is left running when this returns or raises
    shares += [f.result() for f in futures]
    results: list[Any] = [None] * len(items)
    for k, values in enumerate(shares):
        results[k::n] = values
    return results


def _run_one(
    fn: Callable,
    index: int,
    seed: Any,
    settings: dict,
    limit: bool = True,
    threads: int | None = None,
) -> tuple[int, Any]:
    """One run, with one BLAS thread (``limit``: set here) and ``threads`` threads for
    :func:`thread_map` (None: unchanged); its failure named by its seed."""
    from threadpoolctl import threadpool_limits

    try:
        with (
            threadpool_limits(limits=1) if limit else contextlib.nullcontext(),
            thread_limit(threads) if threads is not None else contextlib.nullcontext(),
        ):
            return index, fn(seed, **settings)
    except Exception as err:
        name = getattr(fn, "__qualname__", repr(fn))
        raise SeedFailed(
            seed, f"{name}: seed {seed!r} failed: {type(err).__name__}: {err}"
        ) from err


def map_seeds(
    fn: Callable[..., Any],
    seeds: Iterable[Any],
    n_jobs: int | None = None,
    desc: str | None = None,
    progress: bool = True,
    on_result: Callable[[Any, Any], None] | None = None,
    **settings: Any,
) -> list[Any]:
    """``[fn(seed, **settings) for seed in seeds]``, the runs spread over worker processes.

    Parameters
    ----------
    fn
        A module-level function ``fn(seed, **settings)``; its result must pickle.
    seeds
        The runs' seeds (any picklable items, in the order the results come back).
    n_jobs
        Worker processes (joblib's ``loky`` backend); 1 runs in this process, -1 uses every
        core, None the current setting (:func:`current_jobs`).  Inside :func:`configure`
        with a scheduler the runs go to the Dask cluster instead.
    desc
        The label of the progress bar (the experiment's name, say).
    progress
        Show a tqdm bar over the finished runs.
    on_result
        If given, called as ``on_result(seed, result)`` in this process as each run finishes
        (in the order they finish), e.g. to save it at once: a run that is stopped then keeps
        the seeds it finished.
    **settings
        Passed to every run unchanged.

    Returns
    -------
    list
        One result per seed, in the order of ``seeds``: the same values, bit for bit, for
        every ``n_jobs`` and on a cluster.

    Raises
    ------
    ValueError
        If ``n_jobs`` is not a positive int or -1, or ``fn`` is not callable.
    SeedFailed
        If a run raises; it names the seed, and no further runs are started.
    """
    if not callable(fn):
        raise ValueError(f"fn must be a function fn(seed, **settings), got {fn!r}")
    if on_result is not None and not callable(on_result):
        raise ValueError(f"on_result must be a function on_result(seed, result), got {on_result!r}")
    seeds = list(seeds)
    jobs = current_jobs() if n_jobs is None else check_jobs(n_jobs)
    client = _STATE["scheduler"]
    bar = None
    if progress and seeds:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(seeds), desc=desc or getattr(fn, "__name__", None), leave=False)
    results: list[Any] = [None] * len(seeds)
    try:
        if client is None and (jobs == 1 or len(seeds) == 1):
            from threadpoolctl import threadpool_limits

            with threadpool_limits(limits=1):  # once for the loop: as in a worker
                for i, seed in enumerate(seeds):
                    results[i] = _run_one(fn, i, seed, settings, limit=False)[1]
                    if on_result is not None:
                        on_result(seed, results[i])
                    if bar is not None:
                        bar.update(1)
            return results
        from joblib import Parallel, delayed, parallel_config

        backend = {"backend": "dask"} if client is not None else {"backend": "loky", "n_jobs": jobs}
        # the workers fill the cores: each run's own threads share what is left (none on Dask)
        threads = 1 if client is not None else max(1, min(current_threads(), cpu_count() // jobs))
        with parallel_config(**backend):
            runs = Parallel(return_as="generator_unordered")(
                delayed(_run_one)(fn, i, seed, settings, threads=threads)
                for i, seed in enumerate(seeds)
            )
            for i, result in runs:
                results[i] = result
                if on_result is not None:
                    on_result(seeds[i], result)
                if bar is not None:
                    bar.update(1)
        return results
    finally:
        if bar is not None:
            bar.close()
