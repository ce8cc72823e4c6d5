"""What a "build it" checker says when the learner's function disagrees with the package's.

A checker of an ``implement`` exercise draws cases with the ``rng`` it is given, calls the
learner's function and the package's reference on each, and reports the first case where they
disagree, as precisely as the numbers allow (:func:`compare`).  The exercise-specific
diagnoses (a missing determinant factor, a bootstrapped terminal state) are tried first by the
checker itself; these are the generic ones that apply to any array.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

__all__ = ["across_cases", "compare", "first_disagreement", "later_pairs"]


def compare(
    got: object, want: object, name: str = "the result", rtol: float = 1e-6, atol: float = 1e-9
) -> str | None:
    """``None`` if ``got`` matches ``want`` to the tolerances, else a sentence on how it differs.

    Tells apart: not a number/array, wrong shape, non-finite entries, the sign flipped, the
    transpose; otherwise a number is shown beside the right one and an array gets its
    largest error.  (A constant factor or offset is a pattern over several cases: see
    :func:`across_cases`.)
    """
    want = np.asarray(want, dtype=float)
    try:
        got_arr = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return f"{name} should be a number or an array of numbers, got {type(got).__name__}."
    if got_arr.shape != want.shape:
        if got_arr.size == want.size:
            return f"{name} has shape {got_arr.shape}; it should be {want.shape} (same entries?)."
        return f"{name} has shape {got_arr.shape}; it should have shape {want.shape}."
    if not np.all(np.isfinite(got_arr)):
        return f"{name} has non-finite entries (nan or inf)."
    if np.allclose(got_arr, want, rtol=rtol, atol=atol):
        return None
    if (
        want.ndim == 2
        and want.shape[0] == want.shape[1]
        and np.allclose(got_arr.T, want, rtol, atol)
    ):
        return f"{name} is the transpose of what it should be."
    if np.allclose(-got_arr, want, rtol=rtol, atol=atol):
        return f"{name} has the wrong sign."
    if want.ndim == 0:
        return f"{name} is {float(got_arr):.6g}; the right value is {float(want):.6g}."
    err = float(np.max(np.abs(got_arr - want)))
    return f"{name} differs from the right answer by up to {err:.3g}."


def _ratio(got: object, want: object) -> float | None:
    """The one factor r with got = r * want (entries where want is 0 must be 0), or None."""
    try:
        g, w = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    except (TypeError, ValueError):
        return None
    nonzero = np.abs(w) > 1e-12
    if g.shape != w.shape or not np.any(nonzero) or not np.all(np.isfinite(g)):
        return None
    r = g[nonzero] / w[nonzero]
    if np.allclose(r, r[0], rtol=1e-6) and np.allclose(g[~nonzero], 0.0, atol=1e-9):
        return float(r[0])
    return None


def _offset(got: object, want: object) -> float | None:
    """The one constant c with got = want + c (every entry), or None."""
    try:
        d = np.asarray(got, dtype=float) - np.asarray(want, dtype=float)
    except (TypeError, ValueError):
        return None
    if d.size == 0 or not np.all(np.isfinite(d)):
        return None
    d = np.ravel(d)
    return float(d[0]) if np.allclose(d, d[0], rtol=1e-6, atol=1e-9) else None


def across_cases(pairs: Iterable[tuple[object, object]], name: str = "the result") -> str | None:
    """What two or more wrong cases have in common, or ``None``.

    ``pairs`` are ``(yours, right)`` of the cases the learner's answer got wrong (the first
    one first).  A constant factor (yours = r x right) or an added constant (yours = right +
    c) is named only when at least two cases share the same one: in a single case every
    wrong number is *some* multiple of the right one.
    """
    ratios, offsets, n = [], [], 0
    for got, want in pairs:
        n += 1
        ratios.append(_ratio(got, want))
        offsets.append(_offset(got, want))
    if n < 2:
        return None
    if all(r is not None and abs(r) < 1e-12 for r in ratios):
        return f"in all {n} cases it got wrong, {name} is 0: a term is missing, not a factor."
    if all(r is not None for r in ratios) and np.allclose(ratios, ratios[0], rtol=1e-6):
        return (
            f"in all {n} cases it got wrong, {name} is off by the same constant factor: yours is "
            f"{ratios[0]:.4g} times the right one."
        )
    if all(c is not None for c in offsets) and np.allclose(offsets, offsets[0], rtol=1e-6):
        c = offsets[0]
        more = "more" if c > 0 else "less"
        return (
            f"in all {n} cases it got wrong, {name} is off by the same added constant: yours is "
            f"{abs(c):.4g} {more} than the right one."
        )
    return None


def later_pairs(
    yours: Callable, reference: Callable, cases: Iterable[tuple[str, tuple]], name: str
) -> list[tuple[object, object]]:
    """``(yours, right)`` on the ``(description, args)`` cases where they disagree.

    For :func:`across_cases` after a first wrong case; stops at the first case where the
    learner's function raises (the first wrong case is what the learner is told about).
    """
    pairs = []
    for _, args in cases:
        try:
            got = yours(*_copied(args))
        except Exception:
            break
        want = reference(*_copied(args))
        if compare(got, want, name):
            pairs.append((got, want))
    return pairs


def first_disagreement(
    yours: Callable,
    reference: Callable,
    cases: Iterable[tuple[str, tuple]],
    name: str = "the result",
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> str | None:
    """Call both functions on each ``(description, args)`` case; the first mismatch, or ``None``.

    The arguments are copied before each call, so a function that writes into its inputs
    cannot change what the other one sees.  Exceptions of the learner's function propagate
    (the exercise machinery turns them into a message).
    """
    for description, args in cases:
        want = reference(*_copied(args))
        got = yours(*_copied(args))
        problem = compare(got, want, name, rtol, atol)
        if problem:
            return f"on {description}: {problem}"
    return None


def _copied(args: tuple) -> tuple:
    return tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
