"""The compiled trigonometric moments and expected costs (pegtutor.step_kernels) against the
NumPy code the course teaches (pegtutor.angles, pegtutor.costs), against finite differences of
their own means, and the switch that chooses between them."""

from __future__ import annotations

import numpy as np
import pytest

from pegtutor import angles, costs, step_kernels
from pegtutor.angles import TipCost, _angle_array, trig_moments_unchecked
from pegtutor.benchmarks import cartpole_swingup, pendulum_swingup
from pegtutor.costs import ConstrainedCost, SaturatingCost
from pegtutor.experiments.pilco_arm import COST_WIDTHS
from pegtutor.scene import default_scene, obstacle_scene

# one worker runs every test of the compiled kernels: each process compiles them once (numba
# takes seconds to tens of seconds), so they are compiled once in a CI run, not once a worker
pytestmark = pytest.mark.xdist_group("compiled-kernels")

pytest.importorskip("numba")

RTOL = 1e-12  # compiled against NumPy: rounding only
FD_TOL = 1e-8  # compiled derivatives against central differences of the compiled mean


def close(a, b, tol: float = RTOL) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    return bool(np.abs(a - b).max(initial=0.0) <= tol * max(1.0, np.abs(b).max(initial=0.0)))


def gaussian(D: int, seed: int, kind: str = "random", scale: float = 0.3):
    """A random mean and a PSD covariance: full rank, or nearly singular (rank D - 1 plus a
    1e-10 ridge)."""
    rng = np.random.default_rng(seed)
    m = rng.normal(0.0, 1.5, D)
    L = scale * rng.standard_normal((D, D))
    if kind == "singular":
        L[:, -1] = 0.0
        S = L @ L.T + 1e-10 * np.eye(D)
    else:
        S = L @ L.T + 1e-3 * np.eye(D)
    return m, (S + S.T) / 2


CASES = [(D, seed, kind) for D in (2, 4) for seed in (0, 1, 2) for kind in ("random", "singular")]


def tip_costs() -> dict:
    return {"cartpole": cartpole_swingup().cost, "pendulum": pendulum_swingup().cost}


def bump_costs() -> dict:
    scene = default_scene()
    wall = obstacle_scene()
    return {
        "arm": SaturatingCost(scene.target, width=COST_WIDTHS),  # the arm's: two widths
        "arm-one-width": SaturatingCost(scene.target, width=0.25),
        "pit": SaturatingCost([0.5], width=0.2),  # D = 2, one coordinate
        "wall-constrained": ConstrainedCost.from_scene(
            wall, goal_width=(0.2, 0.5), weight=2.0, softness=1.0
        ),
    }


def all_costs() -> dict:
    return {**tip_costs(), **bump_costs()}


def cost_gaussian(name: str, cost, seed: int, kind: str):
    D = cost.state_dim if isinstance(cost, TipCost) else (2 if name == "pit" else 4)
    m, S = gaussian(D, seed, kind)
    if not isinstance(cost, TipCost) and name != "pit":  # near the arm's target
        m[:2] = np.asarray(default_scene().target) + 0.2 * m[:2] / 1.5
    return m, S


# -- trigonometric moments ------------------------------------------------------------------------
@pytest.mark.parametrize("grad", [False, True])
@pytest.mark.parametrize(
    "D, dims", [(2, (0,)), (2, (1,)), (2, (0, 1)), (4, (3,)), (4, (1, 3)), (4, ()), (1, (0,))]
)
@pytest.mark.parametrize("seed, kind", [(0, "random"), (1, "random"), (2, "singular")])
def test_trig_moments_match_numpy(D, dims, seed, kind, grad):
    m, S = gaussian(D, seed, kind)
    a = trig_moments_unchecked(m, S, dims, grad, compiled=True)
    b = trig_moments_unchecked(m, S, dims, grad, compiled=False)
    assert a is not b
    for name, want in vars(b).items():
        got = getattr(a, name)
        if want is None:
            assert got is None, name
        else:
            assert close(got, want), name
            assert not got.flags.writeable


def test_trig_moments_angle_dims_as_given():
    """Unsorted angle dims (a list, numpy integers) give the same moments as the NumPy path."""
    m, S = gaussian(4, 5)
    a = angles._trig_moments_compiled(m, S, [np.int64(3), 1], grad=True)
    b = angles._trig_moments(m, S, [3, 1], True)
    for name, want in vars(b).items():
        assert close(getattr(a, name), want), name
    with pytest.raises(ValueError):
        angles._trig_moments_compiled(m, S, [4], grad=False)


def _sym_directions(D: int):
    """(i, j, E) with E the symmetric unit perturbation of S_ij and S_ji; under the symmetric
    convention d F = sum_ij dF/dS_ij E_ij, that is dF/dS_ii or 2 dF/dS_ij."""
    for i in range(D):
        for j in range(i, D):
            E = np.zeros((D, D))
            E[i, j] = E[j, i] = 1.0
            yield i, j, E


@pytest.mark.parametrize("D, dims", [(2, (0, 1)), (4, (3,)), (4, (1, 3))])
@pytest.mark.parametrize("kind", ["random", "singular"])
def test_trig_moments_derivatives_by_finite_differences(D, dims, kind):
    m, S = gaussian(D, 3, kind)
    A = _angle_array(dims, D)  # read-only, the one type the kernel is compiled for
    _, _, dmean_dm, dmean_dS, dcov_dm, dcov_dS = step_kernels.trig_moments(m, S, A, True)
    h = 1e-6
    for d in range(D):
        e = np.zeros(D)
        e[d] = h
        up = step_kernels.trig_moments(m + e, S, A, False)
        down = step_kernels.trig_moments(m - e, S, A, False)
        assert close(dmean_dm[:, d], (up[0] - down[0]) / (2 * h), FD_TOL)
        assert close(dcov_dm[:, :, d], (up[1] - down[1]) / (2 * h), FD_TOL)
    for i, j, E in _sym_directions(D):
        up = step_kernels.trig_moments(m, S + h * E, A, False)
        down = step_kernels.trig_moments(m, S - h * E, A, False)
        f = 1.0 if i == j else 2.0
        assert close(f * dmean_dS[:, i, j], (up[0] - down[0]) / (2 * h), FD_TOL)
        assert close(f * dcov_dS[:, :, i, j], (up[1] - down[1]) / (2 * h), FD_TOL)
    assert close(dmean_dS, dmean_dS.transpose(0, 2, 1), 0.0)
    assert close(dcov_dS, dcov_dS.transpose(0, 1, 3, 2), 0.0)


# -- expected costs -------------------------------------------------------------------------------
def _expected(cost, m, S, grad, var, compiled):
    return cost.expected_unchecked(m, S, grad=grad, var=var, compiled=compiled)


@pytest.mark.parametrize("var", [False, True])
@pytest.mark.parametrize("grad", [False, True])
@pytest.mark.parametrize("seed, kind", [(0, "random"), (1, "random"), (2, "singular")])
@pytest.mark.parametrize("name", list(all_costs()))
def test_expected_cost_matches_numpy(name, seed, kind, grad, var):
    cost = all_costs()[name]
    m, S = cost_gaussian(name, cost, seed, kind)
    a = _expected(cost, m, S, grad, var, True)
    b = _expected(cost, m, S, grad, var, False)
    assert isinstance(a.mean, float) and isinstance(a.var, float)
    assert close(a.mean, b.mean)
    if var:
        assert close(a.var, b.var)
        assert a.var >= 0.0
    else:
        assert np.isnan(a.var) and np.isnan(b.var)
    if grad:
        assert close(a.dm, b.dm)
        assert close(a.dS, b.dS)
        assert a.dm.shape == m.shape and a.dS.shape == S.shape
    else:
        assert a.dm is None and a.dS is None


@pytest.mark.parametrize("name", ["cartpole", "pendulum"])
def test_tip_cost_wide_and_narrow(name):
    """Far from the narrow regime (a wide state, a near-deterministic one) the paths agree."""
    cost = tip_costs()[name]
    D = cost.state_dim
    for scale in (1e-4, 2.0):
        m, S = gaussian(D, 7, scale=scale)
        a = _expected(cost, m, S, True, True, True)
        b = _expected(cost, m, S, True, True, False)
        for x, y in [(a.mean, b.mean), (a.var, b.var), (a.dm, b.dm), (a.dS, b.dS)]:
            assert close(x, y)


@pytest.mark.parametrize("kind", ["random", "singular"])
@pytest.mark.parametrize("name", list(all_costs()))
def test_expected_cost_derivatives_by_finite_differences(name, kind):
    cost = all_costs()[name]
    m, S = cost_gaussian(name, cost, 4, kind)
    D = m.shape[0]
    e = _expected(cost, m, S, True, False, True)
    h = 1e-6

    def mean(m, S):
        return _expected(cost, m, S, False, False, True).mean

    for d in range(D):
        dx = np.zeros(D)
        dx[d] = h
        fd = (mean(m + dx, S) - mean(m - dx, S)) / (2 * h)
        assert close(e.dm[d], fd, FD_TOL), d
    for i, j, E in _sym_directions(D):
        fd = (mean(m, S + h * E) - mean(m, S - h * E)) / (2 * h)
        assert close((1.0 if i == j else 2.0) * e.dS[i, j], fd, FD_TOL), (i, j)
    assert close(e.dS, e.dS.T, 0.0)


def test_tip_cost_shares_its_moments_with_the_next_step():
    """The compiled tip cost keeps its moments for the propagation step from the same Gaussian,
    and takes them from there when they came first."""
    cost = tip_costs()["cartpole"]
    m, S = gaussian(4, 8)
    for grad in (True, False):
        e = _expected(cost, m, S, grad, True, True)
        tm = trig_moments_unchecked(m, S, [3], grad, compiled=True)
        assert angles._LAST[1] is tm
        want = angles._trig_moments(m, S, (3,), grad)
        for name, w in vars(want).items():
            assert (getattr(tm, name) is None) if w is None else close(getattr(tm, name), w)
        assert trig_moments_unchecked(m, S, (3,), grad, compiled=True) is tm
        # moments first (computed compiled), then the cost from them
        m2 = m + 0.1
        tm2 = trig_moments_unchecked(m2, S, (3,), grad, compiled=True)
        e2 = _expected(cost, m2, S, grad, True, True)
        assert angles._LAST[1] is tm2
        b2 = _expected(cost, m2, S, grad, True, False)
        assert close(e2.mean, b2.mean) and close(e2.var, b2.var)
        if grad:
            assert close(e2.dm, b2.dm) and close(e2.dS, b2.dS)
        assert close(e.mean, _expected(cost, m, S, grad, False, False).mean)


def test_paths_do_not_share_cached_moments():
    m, S = gaussian(4, 9)
    a = trig_moments_unchecked(m, S, (3,), True, compiled=False)
    b = trig_moments_unchecked(m, S, (3,), True, compiled=True)
    assert a is not b
    assert trig_moments_unchecked(m, S, (3,), True, compiled=True) is b


# -- the switch -----------------------------------------------------------------------------------
def _spy(monkeypatch, module, name: str) -> list:
    calls = []
    real = getattr(module, name)

    def spy(*args, **kwargs):
        calls.append(name)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, spy)
    return calls


@pytest.mark.parametrize("choice, compiled", [("compiled", True), ("numpy", False), (None, False)])
def test_environment_variable_chooses_the_path(monkeypatch, choice, compiled):
    if choice is None:
        monkeypatch.delenv("PEGTUTOR_KERNELS", raising=False)
    else:
        monkeypatch.setenv("PEGTUTOR_KERNELS", choice)
    monkeypatch.setattr(angles, "_LAST", (None, None))  # no moments kept from another test
    calls = []
    for module, name in [
        (angles, "_trig_moments_compiled"),
        (angles, "_tip_expected_compiled"),
        (costs, "_bump_sum_expected_compiled"),
    ]:
        calls += [_spy(monkeypatch, module, name)]
    m, S = gaussian(4, 10)
    trig_moments_unchecked(m, S, (1, 3), True)
    tip_costs()["cartpole"].expected_unchecked(m + 1.0, S, grad=True)
    bump_costs()["arm"].expected_unchecked(m, S, grad=True, var=True)
    assert [len(c) for c in calls] == ([1, 1, 1] if compiled else [0, 0, 0])
    # the explicit argument wins over the environment
    tip_costs()["pendulum"].expected_unchecked(m[:2], S[:2, :2], compiled=not compiled)
    bump_costs()["pit"].expected_unchecked(m[:2], S[:2, :2], compiled=not compiled)
    assert [len(c) for c in calls] == ([1, 1, 1] if compiled else [0, 1, 1])


def test_rollout_entry_points_follow_the_environment(monkeypatch):
    """What a rollout calls (expected(m, S, grad=, var=)) gives the compiled numbers under
    PEGTUTOR_KERNELS=compiled and the NumPy ones without."""
    cost = tip_costs()["cartpole"]
    m, S = gaussian(4, 11)
    monkeypatch.setenv("PEGTUTOR_KERNELS", "compiled")
    a = cost.expected_unchecked(m, S, grad=True, var=True)
    monkeypatch.setenv("PEGTUTOR_KERNELS", "numpy")
    b = cost.expected_unchecked(m, S, grad=True, var=True)
    assert close(a.mean, b.mean) and close(a.dm, b.dm) and close(a.dS, b.dS)
    monkeypatch.setenv("PEGTUTOR_KERNELS", "fast")
    with pytest.raises(ValueError, match="PEGTUTOR_KERNELS"):
        cost.expected_unchecked(m, S)
