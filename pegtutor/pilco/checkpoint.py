"""PILCO's crash-safe checkpoints: a run saved as a folder, read back checked.

A run is a folder

``manifest.json``
    written last, atomically: the format and version, the settings, policy, cost and start
    state, one entry per trial (its record, the name and SHA-256 of its data file), and the
    name and SHA-256 of the GP file.  *The manifest is the commit*: a save is complete when
    its manifest has replaced the previous one.
``trial_NNNN_<hash>.npz``
    one per trial, written once and never rewritten: that trial's transitions (X, Y), its
    real trajectory and its prediction.  A save writes only the trials added since the last
    one, so its cost does not grow with the run.
``gp_<hash>.npz``
    the GP of the latest trial (bounded by PILCO's ``max_data``).

File names carry a prefix of their content's hash, so a new save never overwrites a file
the committed manifest still names; files no manifest names (left by a killed save) are
removed after the next commit.  After a kill at any instant, :func:`load_pilco` finds the
last committed save.  It checks everything it reads (checksums, shapes, counts, the history
against the data, the format version) and raises
:class:`pegtutor.storage.DamagedFileError`, naming the file and what is wrong, rather than
resume from something inconsistent.  The files themselves are written by
:mod:`pegtutor.pilco.checkpoint` (atomic writes, checked reads).

Used by :meth:`pegtutor.pilco.PILCO.save` / :meth:`~pegtutor.pilco.PILCO.load` (taught in
``08_pilco.ipynb``).
"""

from __future__ import annotations

import contextlib
import hashlib
import re
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np

from pegtutor.angles import TipCost
from pegtutor.costs import Bump, ConstrainedCost, SaturatingCost
from pegtutor.gp import GaussianProcess
from pegtutor.pilco.propagation import policy_input
from pegtutor.pilco.trial import TrialRecord
from pegtutor.policies import GPMeanPolicy, LinearPolicy, Policy, RBFPolicy
from pegtutor.sparse_gp import SparseGP
from pegtutor.storage import (
    DamagedFileError,
    _npz_bytes,
    atomic_write,
    read_json,
    read_npz,
    write_json,
)

CHECKPOINT_FORMAT = "pegtutor-pilco-checkpoint"


CHECKPOINT_VERSION = 2


MANIFEST = "manifest.json"


# -- policies and costs as JSON -------------------------------------------------------------------
def policy_from_dict(d: dict) -> Policy:
    """Rebuild a policy from its ``to_dict()``."""
    squash = d.get("squash", "sin")  # files saved before the choice existed are "sin"
    if d.get("kind") == "linear":
        return LinearPolicy(d["A"], d["b"], d["u_max"], squash)
    if d.get("kind") == "rbf":
        return RBFPolicy(d["centres"], d["weights"], d["lengthscales"], d["u_max"], squash)
    if d.get("kind") == "gp-mean":
        return GPMeanPolicy(
            d["centres"], d["targets"], d["lengthscales"], d["u_max"], d["noise"], squash
        )
    raise ValueError(f"unknown policy kind {d.get('kind')!r}")


def _bump_dict(b: Bump) -> dict:
    return {
        "centre": list(b.centre),
        "width": np.asarray(b.width, dtype=float).tolist(),
        "weight": b.weight,
        "dims": list(b.dims),
    }


def cost_to_dict(cost) -> dict:
    """JSON-ready description of a :class:`SaturatingCost`, :class:`ConstrainedCost` or
    :class:`pegtutor.angles.TipCost`."""
    if isinstance(cost, TipCost):
        return {
            "kind": "tip",
            "G": cost.G.tolist(),
            "target": cost.target.tolist(),
            "width": cost.width,
            "angle_dims": list(cost.angle_dims),
        }
    if isinstance(cost, SaturatingCost):
        return {
            "kind": "saturating",
            "target": cost.target.tolist(),
            "width": list(cost.widths) if len(cost.widths) > 1 else cost.width,
            "dims": list(cost.dims),
        }
    if isinstance(cost, ConstrainedCost):
        return {
            "kind": "constrained",
            "goals": [_bump_dict(b) for b in cost.goals],
            "obstacles": [_bump_dict(b) for b in cost.obstacles],
        }
    raise TypeError(f"cannot save a cost of type {type(cost).__name__}")


def cost_from_dict(d: dict):
    """Rebuild a cost from :func:`cost_to_dict`."""
    if d.get("kind") == "tip":
        return TipCost(d["G"], d["target"], d["width"], d["angle_dims"])
    if d.get("kind") == "saturating":
        return SaturatingCost(d["target"], d["width"], d["dims"])
    if d.get("kind") == "constrained":

        def bumps(items):
            return [
                Bump(tuple(b["centre"]), b["width"], b["weight"], tuple(b["dims"])) for b in items
            ]

        return ConstrainedCost(bumps(d["goals"]), bumps(d["obstacles"]))
    raise ValueError(f"unknown cost kind {d.get('kind')!r}")


# -- the checkpoint folder ------------------------------------------------------------------------
_OWNED = re.compile(r"^(trial_\d{4,}_[0-9a-f]{12}\.npz|gp_[0-9a-f]{12}\.npz|\..*\.tmp.*)$")


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _write_blob(folder: Path, stem: str, data: bytes) -> dict:
    sha = _digest(data)
    name = f"{stem}_{sha[:12]}.npz"
    atomic_write(folder / name, data)
    return {"file": name, "sha256": sha}


def _trial_arrays(agent, k: int, rec) -> dict[str, np.ndarray]:
    rows = agent.trial_of == k
    return {
        "X": agent.X[rows],
        "Y": agent.Y[rows],
        "states": np.asarray(rec.states, dtype=float),
        "predicted_means": np.asarray(rec.predicted_means, dtype=float),
        "predicted_covs": np.asarray(rec.predicted_covs, dtype=float),
    }


_ARRAY_FIELDS = ("states", "predicted_means", "predicted_covs")


def save_pilco(agent, path: str | Path) -> Path:
    """Write a PILCO run into the folder ``path`` as a checkpoint (see the module docstring).

    Only the trials not yet in the folder's committed manifest are written; the manifest
    goes last.  Returns the folder.
    """
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    n = len(agent.history)
    if agent.trial_of.size and int(agent.trial_of.max()) >= n:
        raise ValueError(
            f"the data hold transitions of trial {int(agent.trial_of.max())} but the history "
            f"has {n} trials: save after a trial is recorded (PILCO.run does this)"
        )
    cache = getattr(agent, "_checkpoint", None)
    key = str(folder.resolve())
    entries = list(cache["trials"]) if cache and cache["folder"] == key else []
    entries = entries[: min(len(entries), n)]
    for k in range(len(entries), n):
        rec = agent.history[k]
        blob = _write_blob(
            folder, f"trial_{k:04d}", _npz_bytes(_trial_arrays(agent, k, rec), False)
        )
        record = {f: v for f, v in asdict(rec).items() if f not in _ARRAY_FIELDS}
        entries.append({**blob, "rows": int(np.sum(agent.trial_of == k)), "record": record})
    gp = None
    if agent.gp is not None:
        gp = _write_blob(folder, "gp", _npz_bytes(agent.gp._to_arrays(), False))
    m0 = agent.m0
    if m0 is None and agent.history:  # trials run one by one: the start estimated from them
        m0 = agent.start_distribution()[0]
    manifest = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "state_dim": int(agent.state_dim),  # the raw state; the policy reads D + k with angles
        "action_dim": int(agent.policy.action_dim),
        "settings": agent._settings(),
        "policy": agent.policy.to_dict(),
        "cost": cost_to_dict(agent.cost),
        "m0": None if m0 is None else np.asarray(m0).tolist(),
        "custom": {"success": agent._custom_success, "collisions": agent._custom_collisions},
        "gp": gp,
        "trials": entries,
    }
    write_json(folder / MANIFEST, manifest)  # the commit
    agent._checkpoint = {"folder": key, "trials": entries}
    keep = {e["file"] for e in entries} | ({gp["file"]} if gp else set())
    for f in folder.iterdir():
        if _OWNED.match(f.name) and f.name not in keep:
            with contextlib.suppress(OSError):
                f.unlink()
    return folder


def _need(cond: bool, path: Path, problem: str) -> None:
    if not cond:
        raise DamagedFileError(path, problem)


def _read_blob(folder: Path, entry: dict, what: str, mpath: Path) -> dict[str, np.ndarray]:
    _need(
        isinstance(entry, dict) and isinstance(entry.get("file"), str) and "sha256" in entry,
        mpath,
        f"the entry of {what} has no file name and checksum",
    )
    p = folder / entry["file"]
    if not p.is_file():
        raise DamagedFileError(p, f"the file of {what} named by {MANIFEST} is missing")
    data = p.read_bytes()
    _need(_digest(data) == entry["sha256"], p, f"its checksum does not match {MANIFEST} ({what})")
    return read_npz(p, data)


def load_pilco(cls, path: str | Path, env=None, success=None, collisions=None, **overrides):
    """Read the checkpoint folder ``path`` into a ``cls`` (PILCO) object; see :meth:`PILCO.load`."""
    folder = Path(path)
    mpath = folder / MANIFEST
    if not mpath.is_file():
        if (folder / "state.json").is_file():
            raise DamagedFileError(
                folder,
                "it holds an old-style save (state.json, data.npz), which pegtutor no longer "
                "reads; rerun the experiment",
            )
        raise FileNotFoundError(f"no PILCO checkpoint in {str(folder)!r} (no {MANIFEST})")
    m = read_json(mpath)
    _need(
        isinstance(m, dict) and m.get("format") == CHECKPOINT_FORMAT,
        mpath,
        "not a PILCO checkpoint",
    )
    _need(
        m.get("version") == CHECKPOINT_VERSION,
        mpath,
        f"format version {m.get('version')!r}; this pegtutor reads version {CHECKPOINT_VERSION}",
    )
    for key in (
        "state_dim",
        "action_dim",
        "settings",
        "policy",
        "cost",
        "m0",
        "custom",
        "gp",
        "trials",
    ):
        _need(key in m, mpath, f"the entry {key!r} is missing")
    D, F = m["state_dim"], m["action_dim"]
    _need(
        isinstance(D, int) and isinstance(F, int) and D > 0 and F > 0,
        mpath,
        "bad state_dim/action_dim",
    )
    try:
        policy = policy_from_dict(m["policy"])
        cost = cost_from_dict(m["cost"])
    except (KeyError, TypeError, ValueError) as err:
        raise DamagedFileError(mpath, f"the policy or cost cannot be rebuilt ({err})") from None
    settings = m["settings"]
    _need(isinstance(settings, dict) and "horizon" in settings, mpath, "the settings are missing")
    angle_dims = tuple(settings.get("angle_dims") or ())
    Dp = D + len(angle_dims)  # what the policy and the GP read of a state
    _need(
        (policy.state_dim, policy.action_dim) == (Dp, F),
        mpath,
        f"the policy maps R^{policy.state_dim} -> R^{policy.action_dim}, the run has D={D} "
        f"({len(angle_dims)} angles), F={F}",
    )
    allowed = set(cls._SETTINGS)
    unknown = sorted(set(settings) - allowed)
    _need(not unknown, mpath, f"unknown settings {unknown} (written by a newer pegtutor?)")
    custom = m["custom"]
    for name, given in (("success", success), ("collisions", collisions)):
        if custom.get(name) and given is None:
            warnings.warn(
                f"the saved run counted {name} with a custom function, which cannot be saved; "
                f"pass {name}=... to PILCO.load, or later trials use the default",
                UserWarning,
                stacklevel=3,
            )
    settings = {**settings, **overrides}
    settings.setdefault("save_dir", folder)
    horizon = settings.pop("horizon")
    try:
        agent = cls(env, policy, cost, horizon, success=success, collisions=collisions, **settings)
    except (TypeError, ValueError) as err:
        raise DamagedFileError(mpath, f"the saved settings are not valid ({err})") from None

    trials = m["trials"]
    _need(isinstance(trials, list), mpath, "'trials' is not a list")
    X, Y, trial_of, history = [], [], [], []
    fields = set(TrialRecord.__dataclass_fields__) - set(_ARRAY_FIELDS)
    for k, entry in enumerate(trials):
        arrays = _read_blob(folder, entry, f"trial {k}", mpath)
        p = folder / entry["file"]
        rec = entry.get("record")
        _need(
            isinstance(rec, dict) and set(rec) == fields, mpath, f"trial {k}'s record is incomplete"
        )
        _need(rec["trial"] == k, mpath, f"trial {k}'s record says it is trial {rec['trial']}")
        for key in ("X", "Y", *_ARRAY_FIELDS):
            _need(key in arrays, p, f"the array {key!r} is missing")
        rows = entry.get("rows")
        x, y, states = arrays["X"], arrays["Y"], arrays["states"]
        _need(x.shape == (rows, Dp + F), p, f"X has shape {x.shape}, expected ({rows}, {Dp + F})")
        _need(y.shape == (rows, D), p, f"Y has shape {y.shape}, expected ({rows}, {D})")
        _need(
            states.shape == (rows + 1, D),
            p,
            f"states has shape {states.shape}, expected ({rows + 1}, {D})",
        )
        _need(np.array_equal(y, states[1:] - states[:-1]), p, "Y is not the change of the states")
        _need(
            np.allclose(x[:, :Dp], policy_input(states[:-1], angle_dims), rtol=0, atol=1e-12),
            p,
            "X does not start with the states",
        )
        X.append(x)
        Y.append(y)
        trial_of.append(np.full(rows, k, dtype=int))
        history.append(TrialRecord(**rec, **{f: arrays[f].tolist() for f in _ARRAY_FIELDS}))
    if trials:
        agent.X, agent.Y, agent.trial_of = np.vstack(X), np.vstack(Y), np.concatenate(trial_of)
    agent.history = history
    if m["gp"] is not None:
        arrays = _read_blob(folder, m["gp"], "the GP", mpath)
        try:
            model = SparseGP if "Xu" in arrays else GaussianProcess
            agent.gp = model._from_arrays(arrays)
        except (KeyError, ValueError) as err:
            raise DamagedFileError(folder / m["gp"]["file"], f"not a GP ({err})") from None
        _need(
            (agent.gp.n_inputs, agent.gp.n_outputs) == (Dp + F, D),
            folder / m["gp"]["file"],
            f"the GP maps R^{agent.gp.n_inputs} -> R^{agent.gp.n_outputs}, "
            f"expected R^{Dp + F} -> R^{D}",
        )
    if m["m0"] is not None:
        try:
            agent.m0 = np.array(m["m0"], dtype=float)
        except (TypeError, ValueError):
            agent.m0 = None
        _need(
            agent.m0 is not None and agent.m0.shape == (D,),
            mpath,
            "the start state m0 is not a vector of length D",
        )
    given_mean = m["settings"].get("start_mean") is not None
    _need(
        (m["m0"] is not None) if trials else (m["m0"] is None or given_mean),
        mpath,
        "the start state and the trials disagree",
    )
    agent._checkpoint = {"folder": str(folder.resolve()), "trials": list(trials)}
    return agent
