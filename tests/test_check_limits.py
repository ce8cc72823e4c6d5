"""``check`` under hostile answers: a time limit per answer, exits and interrupts as verdicts,
and a misspelt key said as such (``pegtutor/exercises/_limits.py``)."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from pegtutor.exercises import (
    _REGISTRY,
    TIME_LIMIT,
    check,
    exercise,
    grade,
    is_correct,
    registry,
)


@pytest.fixture
def calls_it():
    """A test exercise whose checker calls the learner's function once: right if it returns 0."""
    registry()  # the course's checkers imported first: the timings below are the check's own
    exercise("00.test-calls-it", kind="implement")(lambda fn, rng: fn(rng.normal()) == 0)
    yield "00.test-calls-it"
    del _REGISTRY["00.test-calls-it"]


def _spin(x):
    while True:
        pass


def _checked_in(seconds_limit, key, answer, capsys):
    t0 = time.monotonic()
    check(key, answer, time_limit=seconds_limit)
    return time.monotonic() - t0, capsys.readouterr().out


@pytest.mark.parametrize("answer", [_spin, lambda x: time.sleep(60)], ids=["loop", "sleep"])
def test_an_answer_that_runs_for_ever_is_stopped_at_the_limit(calls_it, answer, capsys):
    spent, out = _checked_in(0.5, calls_it, answer, capsys)
    assert 0.45 <= spent < 5, spent  # stopped at the limit, not after the 60 s of the answer
    assert "Not yet" in out and "time limit of 0.5 s" in out
    assert not is_correct(calls_it, answer, time_limit=0.5)
    points, feedback = grade(calls_it, answer, seed=1, time_limit=0.5)
    assert points == 0 and "time limit" in feedback
    # nothing is left armed: a right answer afterwards is right, and no late alarm arrives
    assert is_correct(calls_it, lambda x: 0)
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    time.sleep(0.7)


def test_the_limit_works_off_the_main_thread_and_leaves_nothing_behind(calls_it):
    results = {}

    def worker():
        t0 = time.monotonic()
        results["looping"] = is_correct(calls_it, _spin, time_limit=0.5)
        results["spent"] = time.monotonic() - t0
        results["right"] = is_correct(calls_it, lambda x: 0, time_limit=0.3)
        try:  # a late watchdog would raise in here
            t1 = time.monotonic()
            while time.monotonic() - t1 < 1.0:
                pass
            results["late"] = None
        except BaseException as err:
            results["late"] = type(err).__name__

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join(20)
    assert not thread.is_alive()
    assert results["looping"] is False and 0.45 <= results["spent"] < 5
    assert results["right"] is True and results["late"] is None


def test_an_alarm_armed_before_the_check_still_rings(calls_it):
    rung = []
    previous = signal.signal(signal.SIGALRM, lambda *a: rung.append(time.monotonic()))
    try:
        t0 = time.monotonic()
        signal.setitimer(signal.ITIMER_REAL, 0.6)
        assert is_correct(calls_it, lambda x: 0, time_limit=5)
        assert signal.getitimer(signal.ITIMER_REAL)[0] > 0  # re-armed with what was left
        while not rung and time.monotonic() - t0 < 5:
            time.sleep(0.05)
        assert rung and 0.5 <= rung[0] - t0 < 3
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize(
    ("raises", "said"),
    [
        (SystemExit(3), "called exit() (SystemExit 3)"),
        (KeyboardInterrupt(), "interrupted (KeyboardInterrupt)"),
    ],
    ids=["exit", "interrupt"],
)
def test_exit_and_interrupt_from_the_answer_become_a_verdict(calls_it, raises, said, capsys):
    def answer(x):
        raise raises

    check(calls_it, answer)  # returns: nothing escapes
    out = capsys.readouterr().out
    assert out.startswith(f"[{calls_it}] Not yet.") and said in out
    assert is_correct(calls_it, answer) is False
    assert grade(calls_it, answer, seed=1)[0] == 0


def test_no_limit_lets_a_slow_right_answer_finish(calls_it):
    def slow(x):
        time.sleep(0.4)
        return 0

    assert not is_correct(calls_it, slow, time_limit=0.1)
    assert is_correct(calls_it, slow, time_limit=None)
    assert TIME_LIMIT >= 1  # the default leaves room for every course checker (see below)


def test_a_misspelt_key_is_not_a_wrong_answer(capsys):
    with pytest.raises(KeyError, match=r"no exercise called .00\.hole-cels.*00\.hole-cells"):
        is_correct("00.hole-cels", 2)
    assert is_correct("00.hole-cells", 2)  # the right key, the right answer
    check("00.hole-cels", 2)
    assert "no exercise called '00.hole-cels'" in capsys.readouterr().out
    points, feedback = grade("00.hole-cels", 2, seed=1)
    assert points == 0 and "no exercise called '00.hole-cels'" in feedback


@pytest.mark.parametrize("bad", [0, -1, float("nan"), float("inf"), "5", True])
def test_bad_time_limits_are_refused(calls_it, bad, capsys):
    with pytest.raises(ValueError, match="time_limit"):
        is_correct(calls_it, lambda x: 0, time_limit=bad)
    check(calls_it, lambda x: 0, time_limit=bad)  # check never raises: it says so
    assert "time_limit" in capsys.readouterr().out
    assert grade(calls_it, lambda x: 0, seed=1, time_limit=bad)[0] == 0


def test_os_exit_is_not_caught_but_kills_only_a_child(calls_it):
    """``os._exit`` ends the process at once (no exception to catch): in a notebook that is
    the kernel, and the classroom grader gives that submission its own row
    (tests/test_classroom_sandbox.py).  Here: the child dies, the parent goes on."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover (the child)
        check(calls_it, lambda x: os._exit(7))
        os._exit(0)
    _, status = os.waitpid(pid, 0)
    assert os.WEXITSTATUS(status) == 7
    assert is_correct(calls_it, lambda x: np.zeros(()))
