"""What every Gaussian process of the package offers: the interface :class:`GPModel`.

Both GPs, the full :class:`pegtutor.gp.GaussianProcess` and the sparse
:class:`pegtutor.sparse_gp.SparseGP`, subclass :class:`GPModel`; moment matching
(:mod:`pegtutor.moment_matching`), :func:`pegtutor.angles.gp_gain` and PILCO read a model only
through it ("where do the weights sit?" is :attr:`GPModel.weight_inputs_`), and saving and
loading go through its :meth:`~GPModel.to_arrays` / :meth:`~GPModel.from_arrays` pair.
Re-exported by :mod:`pegtutor.gp`.

Not taught on its own: ``06_gaussian_processes.ipynb`` uses the full GP,
``11_swing_up.ipynb`` the sparse one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pegtutor.storage import DamagedFileError, read_npz, write_npz

__all__ = ["GPModel"]


# --------------------------------------------------------------------------- the interface
class GPModel:
    """What both GPs of the package offer, full (:class:`GaussianProcess`) and sparse
    (:class:`pegtutor.sparse_gp.SparseGP`): the interface moment matching
    (:mod:`pegtutor.moment_matching`), :func:`pegtutor.angles.gp_gain` and PILCO read.

    A subclass sets the training data ``X_`` (n, D), ``Y_`` (n, E) when it is fitted and
    provides ``weight_inputs_``, ``beta_`` (E, n_w), ``Kinv_`` (E, n_w, n_w), the
    hyperparameters ``lengthscales`` (E, D), ``signal_var`` (E,), ``noise_var`` (E,),
    ``predict`` and the pair :meth:`to_arrays` / :meth:`from_arrays`; saving and loading
    go through them.
    """

    #: Said by :meth:`_require_data` before the model is fitted.
    _NO_DATA = "the GP has no data yet: call fit(X, Y) first"
    #: What a file of this model is called in the error of :meth:`load`.
    _SAVED = "saved GP"

    X_: np.ndarray | None = None
    Y_: np.ndarray | None = None

    @property
    def weight_inputs_(self) -> np.ndarray:
        """(n_w, D) the inputs the weights ``beta_`` and ``Kinv_`` sit on: the training inputs
        of a full GP, the pseudo-inputs of a sparse one (what moment matching sums over)."""
        raise NotImplementedError

    @property
    def n_inputs(self) -> int:
        """D, the input dimension."""
        self._require_data()
        return self.X_.shape[1]

    @property
    def n_outputs(self) -> int:
        """E, the number of outputs (independent GPs)."""
        self._require_data()
        return self.Y_.shape[1]

    def _require_data(self) -> None:
        if self.X_ is None:
            raise ValueError(self._NO_DATA)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays that describe the fitted model (what :meth:`save` writes)."""
        raise NotImplementedError

    @classmethod
    def from_arrays(cls, f: dict[str, np.ndarray]) -> GPModel:
        """The model :meth:`to_arrays` described."""
        raise NotImplementedError

    def save(self, path: str | Path) -> None:
        """Write the model's :meth:`to_arrays` to an ``.npz`` file (no pickle; atomic, through
        :mod:`pegtutor.storage`)."""
        write_npz(path, **self.to_arrays())

    @classmethod
    def load(cls, path: str | Path) -> GPModel:
        """Read a model written by :meth:`save` (a damaged file raises
        :class:`pegtutor.storage.DamagedFileError`, naming it)."""
        f = read_npz(path)
        try:
            return cls.from_arrays(f)
        except (KeyError, ValueError) as err:
            raise DamagedFileError(path, f"not a {cls._SAVED} ({err})") from None
