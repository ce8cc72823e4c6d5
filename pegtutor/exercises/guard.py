"""A build-it answer must do the work itself and leave its inputs as it found them.

While the learner's function runs under :func:`pegtutor.exercises.check` (and ``grade``, and
so the classroom grader), :func:`guarded` watches two things:

- **Delegation.**  Each ``implement`` exercise names, in the registry, the package functions
  that compute its answer (``refuses``: import paths such as ``"pegtutor.mdp.bellman_sweep"``,
  resolved when the check runs; ``"numpy.linalg.inv: why"`` refuses a tool the exercise's
  text rules out, with the reason).  A profile hook (``sys.setprofile``, and
  ``threading.setprofile`` for threads the learner starts) sees every Python call made while
  the learner's function runs and compares the called code with those functions' code: by
  its file and first line, so a function object captured earlier, an alias, ``importlib``,
  a ``def`` that wraps it, a copy made with ``code.replace`` or a package function that calls
  it internally (``GaussianProcess.predict`` behind ``gp_predict_reference``) are all the
  same call.  The answer is then refused, naming what it called.  What an exercise may build
  on (``may_call``, e.g. ``moment_match`` for ``08.propagate``) is never in ``refuses``.
- **Inputs.**  Every array argument (and the arrays inside lists, tuples and objects such as
  a GP) is compared with a copy taken before the call; a change is refused naming the
  argument.  Arguments the exercise's contract updates in place (``in_place``, e.g. ``Q`` of
  ``02.q-update``) are exempt; their checker checks the update itself.

``assemble`` exercises are watched the same way: the learner's loop or chain must not call
the package's whole algorithm (``q_learning``, ``rollout``, ``PILCO.run``, ...).  The pieces
the checker hands the learner to build with are package code that may call those functions
internally; they are wrapped in :func:`unwatched`, which pauses the watch while they run.

A function that switches the hook off (``sys.setprofile(None)``) is refused too.  This is a
guard against handing the work back, not a sandbox: running the grader in a separate process
is the classroom grader's business.  Used by ``pegtutor.exercises``; taught nowhere.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil
import sys
import threading
from collections.abc import Callable, Sequence

import numpy as np

from pegtutor.exercises._limits import TimeUp

__all__ = ["RaisedOnCase", "Refused", "call_on", "guarded", "resolve", "unwatched"]


class Refused(Exception):
    """The learner's function called what it must not, or changed its inputs."""


class RaisedOnCase(Exception):
    """The learner's function raised on one of the checker's cases (the message names it)."""


def call_on(fn: Callable, args: tuple, description: str):
    """``fn(*args)``; an error it raises is re-raised as :class:`RaisedOnCase` naming the case.

    A function hard-coded to one size typically crashes on another (an index out of range,
    shapes that do not align): the learner is told on which case, sizes included.
    ``NotImplementedError`` (a stub), :class:`Refused` and ``RecursionError`` pass unchanged.
    """
    try:
        return fn(*args)
    except (NotImplementedError, Refused, RecursionError):
        raise
    except Exception as err:
        text = str(err)
        text = text[:300] + " ..." if len(text) > 300 else text
        what = f"{type(err).__name__}: {text}" if text else type(err).__name__
        raise RaisedOnCase(f"on {description}: your function raised {what}.") from err


def resolve(path: str) -> object:
    """The object at import path ``path`` (``"pkg.module.name"`` or ``"pkg.module.Class.attr"``).

    The longest importable prefix is imported and the rest looked up as attributes.  When that
    fails, the last name is looked for in the submodules of the package the path names (so a
    module turned into a package, ``pegtutor.pilco`` -> ``pegtutor/pilco/``, keeps working).
    Raises ``ImportError`` when it cannot be found.
    """
    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for name in parts[cut:]:
                obj = inspect.getattr_static(obj, name)
                if isinstance(obj, staticmethod | classmethod):
                    obj = obj.__func__
            return obj
        except AttributeError:
            break
    # the name may have moved into a submodule of the package
    for cut in range(len(parts) - 1, 0, -1):
        try:
            pkg = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for info in pkgutil.walk_packages(getattr(pkg, "__path__", []), pkg.__name__ + "."):
            try:
                return resolve(".".join([info.name, *parts[cut:]]))
            except ImportError:
                continue
        break
    raise ImportError(f"cannot resolve {path!r}")


def _codes(obj: object) -> list:
    """The code objects that run when ``obj`` (a function, method, property) is called."""
    if isinstance(obj, property):
        return [c for f in (obj.fget, obj.fset) if f is not None for c in _codes(f)]
    if isinstance(obj, functools.partial):
        obj = obj.func
    obj = inspect.unwrap(obj) if callable(obj) else obj
    code = getattr(obj, "__code__", None)
    return [code] if code is not None else []


def split_rule(entry: str) -> tuple[str, str]:
    """``"path"`` or ``"path: why it is refused"`` -> ``(path, why)`` (``why`` may be empty)."""
    path, _, why = entry.partition(":")
    return path.strip(), why.strip()


@functools.cache
def _targets(entries: tuple[str, ...]) -> dict[str, dict[int, str]]:
    """``filename -> first line -> entry`` for the code of every resolvable refused entry."""
    table: dict[str, dict[int, str]] = {}
    for entry in entries:
        path, _ = split_rule(entry)
        try:
            obj = resolve(path)
        except ImportError:
            continue  # tests/test_exercises.py checks that every registered path resolves
        for code in _codes(obj):
            table.setdefault(code.co_filename, {})[code.co_firstlineno] = entry
    return table


# -- the inputs ------------------------------------------------------------------------------
def _snapshot(value: object, depth: int = 0):
    if isinstance(value, np.ndarray):
        return ("array", value.copy())
    if depth > 2:
        return None
    if isinstance(value, list | tuple):
        return ("seq", [_snapshot(v, depth + 1) for v in value])
    if isinstance(value, dict):
        return ("dict", {k: _snapshot(v, depth + 1) for k, v in value.items()})
    attrs = getattr(value, "__dict__", None)
    if isinstance(attrs, dict) and not inspect.ismodule(value) and not callable(value):
        arrays = {k: v.copy() for k, v in attrs.items() if isinstance(v, np.ndarray)}
        return ("object", arrays) if arrays else None
    return None


def _changed(value: object, snap, where: str) -> str | None:
    """Where ``value`` differs from its snapshot (``"S"``, ``"goals[0][1]"``, ``"gp.X_"``)."""
    if snap is None:
        return None
    kind, saved = snap
    if kind == "array":
        same = (
            isinstance(value, np.ndarray)
            and value.shape == saved.shape
            and np.array_equal(value, saved, equal_nan=value.dtype.kind in "fc")
        )
        return None if same else where
    if kind == "seq":
        if len(value) != len(saved):
            return where
        for i, (v, s) in enumerate(zip(value, saved, strict=True)):
            found = _changed(v, s, f"{where}[{i}]")
            if found:
                return found
        return None
    if kind == "dict":
        for k, s in saved.items():
            found = _changed(value.get(k), s, f"{where}[{k!r}]")
            if found:
                return found
        return None
    attrs = getattr(value, "__dict__", {})
    for k, s in saved.items():
        found = _changed(attrs.get(k), ("array", s), f"{where}.{k}")
        if found:
            return found
    return None


def _names(fn: Callable, args: tuple, kwargs: dict) -> list[tuple[str, object]]:
    try:
        bound = inspect.signature(fn).bind(*args, **kwargs)
        return list(bound.arguments.items())
    except (TypeError, ValueError):
        named = [(f"argument {i + 1}", a) for i, a in enumerate(args)]
        return named + list(kwargs.items())


# -- the calls -------------------------------------------------------------------------------
class _Watch:
    """The profile hook: records the first refused function entered."""

    def __init__(self, table: dict[str, dict[int, str]]):
        self.table = table
        self.hit: str | None = None

    def __call__(self, frame, event, arg):
        if event == "call":
            lines = self.table.get(frame.f_code.co_filename)
            if lines is not None and self.hit is None:
                self.hit = lines.get(frame.f_code.co_firstlineno)
        return None


def _delegation_message(entry: str, may_call: Sequence[str]) -> str:
    path, why = split_rule(entry)
    if why:
        return f"your function calls {path}: {why}."
    allowed = (
        f" You may build on {', '.join(may_call)}." if may_call else " Plain numpy is the tool."
    )
    return (
        f"your function calls {path}, the package's own answer to this exercise: write it "
        f"yourself.{allowed}"
    )


#: What a refused call does not turn into a refusal: the time limit and the learner's own stop.
_NOT_OUTRANKED = (TimeUp, KeyboardInterrupt, SystemExit, GeneratorExit)


def guarded(
    fn: Callable,
    refuses: Sequence[str] = (),
    may_call: Sequence[str] = (),
    in_place: dict[str, int] | None = None,
) -> Callable:
    """``fn`` wrapped so that each call is watched (see the module's docstring).

    Raises :class:`Refused` after a call of ``fn`` that entered one of ``refuses``, changed an
    argument not in ``in_place`` (``name -> position``: the learner may call the argument
    something else), or switched the profile hook off.  The wrapper keeps
    ``fn``'s name, docstring and signature.
    """
    table = _targets(tuple(refuses))

    @functools.wraps(fn)
    def watched(*args, **kwargs):
        named = _names(fn, args, kwargs)
        exempt = in_place or {}
        snaps = [
            (name, value, _snapshot(value))
            for i, (name, value) in enumerate(named)
            if name not in exempt and i not in exempt.values()
        ]
        watch = _Watch(table)
        before, before_threads = sys.getprofile(), threading.getprofile()
        sys.setprofile(watch)
        threading.setprofile(watch)
        try:
            result = fn(*args, **kwargs)
        except BaseException as err:  # a refused call outranks what went wrong after it
            if watch.hit is not None and not isinstance(err, _NOT_OUTRANKED):
                raise Refused(_delegation_message(watch.hit, may_call)) from err
            raise
        finally:
            tampered = sys.getprofile() is not watch
            sys.setprofile(before)
            threading.setprofile(before_threads)
        if watch.hit is not None:
            raise Refused(_delegation_message(watch.hit, may_call))
        if tampered:
            raise Refused(
                "your function switched off the grader's watch (sys.setprofile): leave it on."
            )
        for name, value, snap in snaps:
            where = _changed(value, snap, name)
            if where:
                raise Refused(
                    f"your function changed its input {where} in place; the caller's data must "
                    f"stay as it was (work on a copy: {name} = {name} + ..., not {name} += ...)."
                )
        return result

    return watched


def unwatched(fn: Callable) -> Callable:
    """``fn`` wrapped so that the watch of :func:`guarded` pauses while it runs.

    For the pieces an ``assemble`` checker hands the learner (``propagate_step`` in
    08.predicted-cost, ``pieces.improve_policy`` in 11.pilco-loop): they are the package's
    own code and may call what the learner's code must not.  The learner cannot reach a
    refused function through them: they run the checker's code on the learner's data.  The
    watch is back on when they return (or raise).
    """

    @functools.wraps(fn)
    def run(*args, **kwargs):
        hook = sys.getprofile()
        if not isinstance(hook, _Watch):
            return fn(*args, **kwargs)
        threads = threading.getprofile()
        sys.setprofile(None)
        threading.setprofile(None)
        try:
            return fn(*args, **kwargs)
        finally:
            sys.setprofile(hook)
            threading.setprofile(threads)

    return run
