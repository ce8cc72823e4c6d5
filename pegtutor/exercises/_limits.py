"""Running a checker on the learner's answer: a time limit, and exits turned into a verdict.

A checker calls the learner's function, and that code may loop for ever, sleep, or call
``exit()``.  :func:`run_learner` runs ``call()`` so that none of it escapes ``check``:

- a time limit: ``TimeUp`` (a ``BaseException``, so a learner's ``except Exception`` does not
  swallow it) is raised in the running code once ``seconds`` have passed.  In the main thread
  (a Jupyter kernel runs cells there) it comes from ``SIGALRM`` (``signal.setitimer``), which
  also interrupts ``time.sleep`` and most blocking calls; an alarm armed before is put back with
  what was left of it.  Off the main thread, or where ``SIGALRM`` does not exist, a watchdog
  thread raises it in the checking thread (``PyThreadState_SetAsyncExc``): that stops Python
  code, but a call blocked inside C (a long ``time.sleep``, a huge matrix product) is stopped
  only when it returns (a limit that fires just as the call ends is taken in, not withdrawn);
- ``SystemExit`` and ``KeyboardInterrupt`` raised by the learner's code become
  :class:`Stopped`, an ordinary exception whose message is the verdict.

Taught nowhere; the exercises of ``00_welcome.ipynb`` show its effect.
"""

from __future__ import annotations

import contextlib
import ctypes
import signal
import threading
import time
from collections.abc import Callable, Iterator

__all__ = ["Stopped", "TimeUp", "run_learner"]


class TimeUp(BaseException):
    """The learner's code ran past the time limit (raised inside it)."""


class Stopped(Exception):
    """The learner's code was stopped (time limit, ``exit()``, an interrupt); says why."""


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    def ring(signum, frame):
        raise TimeUp

    started = time.monotonic()
    previous = signal.signal(signal.SIGALRM, ring)
    earlier, _ = signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if earlier > 0:  # someone else's alarm: re-arm it with what is left (at least 1 ms)
            signal.setitimer(signal.ITIMER_REAL, max(1e-3, earlier - (time.monotonic() - started)))


@contextlib.contextmanager
def _watchdog(seconds: float) -> Iterator[None]:
    target = ctypes.c_ulong(threading.get_ident())
    lock, state = threading.Lock(), {"done": False, "fired": False}

    def fire():
        with lock:
            if not state["done"]:
                state["fired"] = True
                ctypes.pythonapi.PyThreadState_SetAsyncExc(target, ctypes.py_object(TimeUp))

    timer = threading.Timer(seconds, fire)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        with lock:
            state["done"] = True
        if state["fired"]:
            _absorb_pending()


def _absorb_pending() -> None:
    """Take delivery here of a ``TimeUp`` the watchdog set and the code has not yet seen.

    CPython delivers an asynchronous exception at the next loop back-edge, so a short loop
    receives it if it is still pending (a call that ended just as the limit came).  It is not
    withdrawn with ``PyThreadState_SetAsyncExc(id, NULL)``: on CPython 3.11 that leaves the
    thread's eval-breaker flag set, and the next call made under a profile hook (the guard's)
    then spins for ever.
    """
    try:
        for _ in range(1000):
            pass
    except TimeUp:
        pass


def _limit(seconds: float | None):
    if seconds is None:
        return contextlib.nullcontext()
    in_main = threading.current_thread() is threading.main_thread()
    return _alarm(seconds) if in_main and hasattr(signal, "setitimer") else _watchdog(seconds)


def run_learner(call: Callable[[], object], seconds: float | None) -> object:
    """``call()`` with a time limit of ``seconds`` (``None``: none); raises :class:`Stopped`.

    ``Stopped`` says that the answer ran past the limit, called ``exit()`` (``SystemExit``) or
    was interrupted (``KeyboardInterrupt``: the stop button, or a grader's cell time limit).
    Every other exception of ``call`` propagates unchanged.
    """
    try:
        with _limit(seconds):
            return call()
    except TimeUp:
        raise Stopped(
            f"your answer ran past the time limit of {seconds:g} s and was stopped "
            "(an endless loop, or far more work than the exercise needs?)."
        ) from None
    except SystemExit as err:
        raise Stopped(
            f"your answer called exit() (SystemExit {err.code!r}); return a value instead."
        ) from None
    except KeyboardInterrupt:
        raise Stopped(
            "your answer was interrupted (KeyboardInterrupt) before it finished: the stop "
            "button, or, when graded, the cell's time limit."
        ) from None
