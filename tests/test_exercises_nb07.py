"""The checkers of notebook 07, each with right and wrong answers."""

import numpy as np

from pegtutor.exercises import is_correct
from pegtutor.gp import GaussianProcess
from pegtutor.moment_matching import moment_match, sample_outputs
from pegtutor.widgets.moment_matching import fig_3_2_gp


def test_q_value_against_moment_matching():
    # a one-point GP with beta = 1 has mean(m, s^2) = q_1: build it and read q off
    gp = GaussianProcess().set_data([[2.0]], [[1.0]])
    gp.lengthscales, gp.signal_var, gp.noise_var = 1.0, 1.0, 1e-300
    q = moment_match(gp, [0.0], [[3.0]]).mean[0] / gp.beta_[0, 0]
    assert is_correct("07.q-value", q)
    assert not is_correct("07.q-value", np.exp(-2.0))
    assert not is_correct("07.q-value", 0.25)


def test_correlation():
    x, y = sample_outputs(fig_3_2_gp(), [0.6], [[0.35**2]], 200_000, seed=0)
    mc = np.corrcoef(x[:, 0], y[:, 0])[0, 1]
    mm = moment_match(fig_3_2_gp(), [0.6], [[0.35**2]])
    exact = mm.cross_cov[0, 0] / np.sqrt(0.35**2 * mm.cov[0, 0])
    assert abs(mc - exact) < 0.01
    assert is_correct("07.correlation", exact)
    assert not is_correct("07.correlation", mm.cross_cov[0, 0])


def test_total_variance():
    rng = np.random.default_rng(0)
    x = 0.6 + 0.35 * rng.standard_normal(100_000)
    mu, var = fig_3_2_gp().predict(x[:, None])
    assert is_correct("07.total-variance", mu.var() + var.mean())
    assert not is_correct("07.total-variance", mu.var())
