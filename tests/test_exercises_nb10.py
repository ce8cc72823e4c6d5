"""The checker of notebook 10 accepts the right answer and rejects wrong ones."""

from pegtutor.exercises import is_correct
from pegtutor.policies import RBFPolicy


def test_table_vs_policy():
    policy = RBFPolicy.random([0.2, 0.75, 0, 0], 0.1, 2, n_basis=10)
    assert is_correct("10.table-vs-policy", (6400, policy.n_params))
    assert not is_correct("10.table-vs-policy", (1600, policy.n_params))
    assert not is_correct("10.table-vs-policy", (6400, 60))
    assert not is_correct("10.table-vs-policy", 6400)
