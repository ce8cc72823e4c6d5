"""PILCO: long-term prediction through a GP model, analytic policy gradients, the learning loop.

Read it as the algorithm box of the paper, in this order:

``agent``
    :class:`PILCO` and its :meth:`PILCO.run`: random trial(s), then {fit the GP on the
    transitions, optimise the policy on the model, run it on the real environment}, saving
    everything after each trial.  :class:`DynamicsGP` is the model it fits.
``propagation``
    :func:`propagate` (one step ``p(x_t) -> p(u_t) -> p(x_t, u_t) -> p(Delta_t) -> p(x_{t+1})``,
    Eq 3-11, 3-13, 3-14), :func:`rollout` (the horizon, ``J`` and ``dJ/dpsi``, Eq 3-7, 3-18,
    3-19), :func:`simulate_gp` (the Monte Carlo answer it approximates), :func:`policy_input`.
``search``
    :func:`optimise_policy`: L-BFGS-B (or BFGS) on ``J(psi)`` with the analytic gradient.
``trial``
    :class:`TrialRecord`, one row of :attr:`PILCO.history`.
``diagnosis``
    :func:`diagnose`: why a run did not succeed (the model has not seen the goal, the search
    is stuck, the horizon is too short, the model is wrong, a late hold), as a
    :class:`Diagnosis`.
``checkpoint``
    the crash-safe folder :meth:`PILCO.save` writes and :meth:`PILCO.load` reads.
``plots``
    :func:`plot_prediction`, :func:`plot_history`, :func:`draw_trial`, :func:`replay`.
``chain_kernels``, ``fused_step``
    not taught: the compiled chain rule of a step, and a step with angles as one compiled
    call, taken with ``PEGTUTOR_KERNELS=compiled`` (:mod:`pegtutor.numerics`); the NumPy code
    of ``propagation`` is their oracle.

PILCO runs on any Gymnasium environment; the peg task's own rules (collision probability
against the scene, a trial's outcome in words) are in :mod:`pegtutor.peg_task`.  Every name
below is importable from ``pegtutor.pilco``.

Taught in ``08_pilco.ipynb`` (and used in ``09_constrained_costs.ipynb``).
"""

from pegtutor.peg_task import collision_probability, trial_outcome
from pegtutor.pilco.agent import (
    MAX_LENGTHSCALE,
    MAX_SNR,
    PILCO,
    DynamicsGP,
    StartOutsideWarning,
)
from pegtutor.pilco.checkpoint import cost_from_dict
from pegtutor.pilco.diagnosis import CAUSES, Diagnosis, diagnose
from pegtutor.pilco.plots import draw_trial, plot_history, plot_prediction, replay
from pegtutor.pilco.propagation import (
    ROUNDING_TOL,
    IndefiniteCovarianceError,
    Prediction,
    RoundingJitterWarning,
    policy_input,
    propagate,
    rollout,
    simulate_gp,
)
from pegtutor.pilco.search import OPTIMISERS, optimise_policy
from pegtutor.pilco.trial import TrialRecord

__all__ = [
    "CAUSES",
    "MAX_LENGTHSCALE",
    "MAX_SNR",
    "OPTIMISERS",
    "PILCO",
    "ROUNDING_TOL",
    "Diagnosis",
    "DynamicsGP",
    "IndefiniteCovarianceError",
    "Prediction",
    "RoundingJitterWarning",
    "StartOutsideWarning",
    "TrialRecord",
    "collision_probability",
    "cost_from_dict",
    "diagnose",
    "draw_trial",
    "optimise_policy",
    "plot_history",
    "plot_prediction",
    "policy_input",
    "propagate",
    "replay",
    "rollout",
    "simulate_gp",
    "trial_outcome",
]
