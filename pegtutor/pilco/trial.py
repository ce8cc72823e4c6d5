"""What one trial on the real system gave: a row of :attr:`pegtutor.pilco.PILCO.history`.

Taught in ``08_pilco.ipynb``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

# documented once, where learners import it: pegtutor.pilco.TrialRecord (two pages of the
# same class make every bare "TrialRecord" in an annotation ambiguous on the web site)
__all__: list[str] = []


@dataclass
class TrialRecord:
    """What one trial on the real system gave (one row of :attr:`PILCO.history`)."""

    trial: int
    kind: str  # "random" or "policy"
    real_cost: float  # sum_t c(x_t), t = 0..T, along the real trajectory (held at its last
    # state if the episode ended early), comparable with the predicted J
    predicted_cost: float | None  # J of the policy that ran, on the model it was learned on
    predicted_sd: float | None  # upper bound on the spread of the predicted cost
    success: bool
    collisions: int
    n_data: int  # transitions in the training set used for this trial's policy
    seconds: float  # wall time of fitting + optimising + running this trial
    states: list = field(default_factory=list)  # the real trajectory, (T+1, D)
    predicted_means: list = field(default_factory=list)  # (T+1, D) or empty
    predicted_covs: list = field(default_factory=list)  # (T+1, D, D) or empty
