"""Shared machinery of the "build it" checkers of notebooks 06-09.

A checker draws a few random cases; on each it computes the package's answer and the answers
that typical mistakes would give (a missing term, a wrong factor).  The learner's answer is
then either right, or equal to one of the mistakes (and the checker names it), or wrong in a
way :func:`pegtutor.exercises.diagnose.compare` describes generically.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from pegtutor.exercises.diagnose import across_cases, compare
from pegtutor.exercises.guard import call_on


def _close(got: object, want: object, rtol: float, atol: float) -> bool:
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return False
    w = np.asarray(want, dtype=float)
    return g.shape == w.shape and bool(np.all(np.isfinite(g))) and np.allclose(g, w, rtol, atol)


def judge(
    yours: Callable,
    cases: Iterable[tuple[str, tuple, object, dict[str, object]]],
    name: str,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    unpack: tuple[str, ...] | None = None,
) -> tuple[bool, str]:
    """Try ``yours`` on each ``(description, args, want, mistakes)`` case.

    ``mistakes`` maps a diagnosis (a sentence) to the answer that mistake gives on this case.
    With ``unpack`` the function returns a tuple and each part (named by ``unpack``) is
    compared separately.  Returns ``(True, "")`` or ``(False, what is wrong on which case)``.
    """
    cases = list(cases)
    for k, (description, args, want, mistakes) in enumerate(cases):
        copied = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
        got = call_on(yours, copied, description)
        parts = _parts(got, want, name, unpack)
        if isinstance(parts, str):
            return False, f"on {description}: {parts}"
        if all(_close(g, w, rtol, atol) for _, g, w in parts):
            continue
        for diagnosis, wrong in mistakes.items():
            wrong_parts = wrong if unpack is not None else (wrong,)
            if all(
                _close(g, w, rtol, atol) or _close(g, m, rtol, atol)
                for (_, g, w), m in zip(parts, wrong_parts, strict=True)
            ) and not all(
                _close(m, w, rtol, atol) for (_, _, w), m in zip(parts, wrong_parts, strict=True)
            ):
                return False, f"on {description}: {diagnosis}"
        for i, (part, g, w) in enumerate(parts):
            problem = compare(g, w, part, rtol, atol)
            if problem:
                later = _wrong_later(yours, cases[k + 1 :], name, unpack, i, rtol, atol)
                pattern = across_cases([(g, w), *later], part)
                return False, f"on {description}: {problem}" + (
                    f" And {pattern}" if pattern else ""
                )
    return True, f"It agrees with pegtutor on {len(cases)} random cases it had never shown you."


def _parts(got, want, name, unpack):
    """``[(part name, yours, right), ...]``, or a sentence when ``got`` has the wrong form."""
    if got is None:
        return f"your {name} returns None: it must return its result."
    if unpack is None:
        return [(name, got, want)]
    if not isinstance(got, tuple | list) or len(got) != len(unpack):
        return f"your {name} must return {len(unpack)} things: {', '.join(unpack)}."
    return list(zip(unpack, got, want, strict=True))


def _wrong_later(yours, cases, name, unpack, i, rtol, atol):
    """``(yours, right)`` of part ``i`` on the later cases the function also gets wrong."""
    pairs = []
    for _, args, want, _ in cases:
        try:
            got = yours(*(a.copy() if isinstance(a, np.ndarray) else a for a in args))
        except Exception:  # the first wrong case is what the learner is told about
            break
        parts = _parts(got, want, name, unpack)
        if isinstance(parts, str):
            break
        _, g, w = parts[i]
        if not _close(g, w, rtol, atol):
            pairs.append((g, w))
    return pairs


def spd(rng: np.random.Generator, d: int, scale: float = 1.0) -> np.ndarray:
    """A random symmetric positive definite (d, d) matrix of typical size ``scale``."""
    G = rng.normal(size=(d, d))
    return scale * (G @ G.T / d + 0.3 * np.eye(d))
