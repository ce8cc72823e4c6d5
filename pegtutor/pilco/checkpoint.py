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
removed after the next commit.  A save first re-reads the folder's committed manifest and
checks every file it names (exists, checksum): it writes again any trial the folder does not
hold intact, and it refuses (:class:`FolderChangedError`) when another writer has committed
to the folder since this agent last saved or read it.  One writer at a time: the first save
takes an advisory lock (``fcntl.flock`` on ``.lock`` in the folder, holding the pid and host)
until :meth:`Checkpoint.close`, garbage collection or the end of the process; a second agent,
in this process or another, gets :class:`FolderLockedError`.  The kernel drops the lock of a
killed process, and the next writer takes it over with a warning.  An agent loaded from a
folder takes the lock over from an agent of the same process (the resumed copy goes on; the
original is refused).  After a kill at any instant, :func:`load_pilco` finds the
last committed save.  It checks everything it reads (checksums, shapes, counts, the history
against the data, the format version) and raises
:class:`pegtutor.storage.DamagedFileError`, naming the file and what is wrong, rather than
resume from something inconsistent.  The files themselves are written by
:mod:`pegtutor.pilco.checkpoint` (atomic writes, checked reads).

What is saved is :meth:`pegtutor.pilco.PILCO.state`, and a read state goes back through
:meth:`~pegtutor.pilco.PILCO.restore`: this module knows the format, the agent knows itself.
Each policy and cost writes and reads its own description (``to_dict`` / ``from_dict``).
Used by :meth:`pegtutor.pilco.PILCO.save` / :meth:`~pegtutor.pilco.PILCO.load` (taught in
``08_pilco.ipynb``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import socket
import warnings
import weakref
from collections.abc import Collection
from dataclasses import asdict
from pathlib import Path

import numpy as np

from pegtutor.angles import TipCost
from pegtutor.costs import ConstrainedCost, SaturatingCost
from pegtutor.gp import GaussianProcess
from pegtutor.pilco.propagation import policy_input
from pegtutor.pilco.trial import TrialRecord
from pegtutor.policies import Policy
from pegtutor.sparse_gp import SparseGP
from pegtutor.storage import (
    DamagedFileError,
    atomic_write,
    npz_bytes,
    read_json,
    read_npz,
    write_json,
)

CHECKPOINT_FORMAT = "pegtutor-pilco-checkpoint"
CHECKPOINT_VERSION = 3
#: Older versions still read, and the settings renamed since each (read under the new names):
#: version 3 renamed maxiter, restarts and gp_restarts (one name per idea across the package).
RENAMED_SETTINGS = {
    2: {"maxiter": "max_iter", "restarts": "n_restarts", "gp_restarts": "gp_n_restarts"}
}
MANIFEST = "manifest.json"
LOCK = ".lock"


class FolderLockedError(RuntimeError):
    """Another agent (of this process or another) is writing to the checkpoint folder."""


class FolderChangedError(RuntimeError):
    """The folder's committed save is not the one this agent last wrote or read."""


#: The costs a checkpoint can rebuild, by the ``kind`` of their ``to_dict()``.
COSTS = {"saturating": SaturatingCost, "constrained": ConstrainedCost, "tip": TipCost}


def cost_from_dict(d: dict):
    """Rebuild a cost from its ``to_dict()`` (the ``kind`` picks the class in :data:`COSTS`)."""
    kind = d.get("kind")
    if kind not in COSTS:
        raise ValueError(f"unknown cost kind {kind!r}")
    return COSTS[kind].from_dict(d)


# -- the checkpoint folder ------------------------------------------------------------------------
_OWNED = re.compile(r"^(trial_\d{4,}_[0-9a-f]{12}\.npz|gp_[0-9a-f]{12}\.npz|\..*\.tmp.*)$")
_ARRAY_FIELDS = ("states", "predicted_means", "predicted_covs")


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _write_blob(folder: Path, stem: str, data: bytes) -> dict:
    sha = _digest(data)
    name = f"{stem}_{sha[:12]}.npz"
    atomic_write(folder / name, data)
    return {"file": name, "sha256": sha}


def _trial_arrays(state: dict, k: int, rec) -> dict[str, np.ndarray]:
    rows = state["trial_of"] == k
    return {
        "X": state["X"][rows],
        "Y": state["Y"][rows],
        "states": np.asarray(rec.states, dtype=float),
        "predicted_means": np.asarray(rec.predicted_means, dtype=float),
        "predicted_covs": np.asarray(rec.predicted_covs, dtype=float),
    }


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


try:
    import fcntl
except ImportError:  # pragma: no cover - not on Windows: no lock, one writer is trusted
    fcntl = None

#: The folders this process holds the lock of: resolved path -> [file descriptor, owner].
_HELD: dict[str, list] = {}


def _release(key: str) -> None:
    held = _HELD.pop(key, None)
    if held is not None:
        with contextlib.suppress(OSError):
            os.ftruncate(held[0], 0)  # an empty lock file: released cleanly
        os.close(held[0])  # closing the descriptor drops the flock


def _holder(fd: int) -> str:
    with contextlib.suppress(OSError, ValueError):
        os.lseek(fd, 0, os.SEEK_SET)
        return os.read(fd, 200).decode().strip()
    return ""


def _lock(folder: Path, key: str, owner: Checkpoint, take_over: bool) -> None:
    """Make ``owner`` the one writer of ``folder`` (see the module docstring)."""
    held = _HELD.get(key)
    if held is not None:
        current = held[1]()
        if current is owner:
            return
        if current is not None and not take_over:
            raise FolderLockedError(
                f"another agent of this process is saving to {str(folder)!r}; save elsewhere, "
                "or close that agent's checkpoint (agent.close()) first"
            )
        held[1] = weakref.ref(owner)
        weakref.finalize(owner, _release_if_owner, key, held[1])
        return
    if fcntl is None:  # pragma: no cover
        return
    fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        who = _holder(fd) or "another process"
        os.close(fd)
        raise FolderLockedError(
            f"{str(folder)!r} is being written by {who}; two writers on one checkpoint folder "
            "would lose trials: save elsewhere, or wait for it to finish"
        ) from None
    stale = _holder(fd)
    if stale:  # its holder ended without releasing it: killed or crashed
        warnings.warn(
            f"took over the lock of {str(folder)!r} from {stale}, which ended without "
            "releasing it (killed?); its last committed save is kept",
            UserWarning,
            stacklevel=4,
        )
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode())
    ref = weakref.ref(owner)
    _HELD[key] = [fd, ref]
    weakref.finalize(owner, _release_if_owner, key, ref)


def _release_if_owner(key: str, ref) -> None:
    held = _HELD.get(key)
    if held is not None and held[1] is ref:
        _release(key)


def _committed(folder: Path) -> tuple[str | None, list]:
    """The checksum of the folder's committed manifest and its trial entries
    (``(None, [])`` when there is no readable manifest)."""
    with contextlib.suppress(OSError, ValueError):
        data = (folder / MANIFEST).read_bytes()
        m = json.loads(data)
        if isinstance(m, dict) and isinstance(m.get("trials"), list):
            return _digest(data), [e for e in m["trials"] if isinstance(e, dict)]
    return None, []


def _same_file(a: dict, b: dict) -> bool:
    return (a.get("file"), a.get("sha256")) == (b.get("file"), b.get("sha256"))


def _intact(folder: Path, entry: dict) -> bool:
    """Whether the file a manifest entry names exists with its checksum."""
    with contextlib.suppress(OSError, TypeError, KeyError):
        return _digest((folder / entry["file"]).read_bytes()) == entry["sha256"]
    return False


class Checkpoint:
    """A checkpoint folder, and the trials already committed to it.

    :meth:`save` writes a run's state (:meth:`pegtutor.pilco.PILCO.state`): it takes the
    folder's lock, re-reads the committed manifest, keeps the trials it names that are this
    run's and intact (file present, checksum right), writes the others, then the manifest.  :meth:`read`
    gives back the state of a folder's last committed save, checked, and the
    ``Checkpoint`` that knows its trials (so the next save goes on from them).
    """

    def __init__(self) -> None:
        self.folder: Path | None = None
        self._key: str | None = None  # the folder, resolved
        self.trials: list[dict] = []  # the manifest's entries of the committed trials
        self._loaded = False  # read from self.folder (so it may take its lock over)
        self._manifest: str | None = None  # checksum of the manifest last written or read here

    def close(self) -> None:
        """Release the folder's lock (also done on garbage collection and at exit)."""
        held = _HELD.get(self._key) if self._key else None
        if held is not None and held[1]() is self:
            _release(self._key)

    def save(self, state: dict, path: str | Path) -> Path:
        """Write ``state`` into the folder ``path`` as a checkpoint (see the module docstring).

        Only the trials not yet in the folder's committed manifest (intact) are written; the
        manifest goes last.  Returns the folder.  Raises :class:`FolderLockedError` when
        another agent holds the folder, :class:`FolderChangedError` when another writer has
        committed to it since this object last saved or read it.
        """
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        history, trial_of = state["history"], state["trial_of"]
        n = len(history)
        if trial_of.size and int(trial_of.max()) >= n:
            raise ValueError(
                f"the data hold transitions of trial {int(trial_of.max())} but the history "
                f"has {n} trials: save after a trial is recorded (PILCO.run does this)"
            )
        key = str(folder.resolve())
        _lock(folder, key, self, take_over=self._loaded and self._key == key)
        self._loaded = False
        sha, committed = _committed(folder)
        known = self.trials if self._key == key else None
        if known is not None and sha != self._manifest:
            raise FolderChangedError(
                f"another writer has committed to {str(folder)!r} since this agent last saved "
                f"or read it (the folder now holds {len(committed)} trials); PILCO.load it "
                "again, or save elsewhere"
            )
        # a committed trial is kept if it is the one this agent knows and its file is intact
        entries = []
        for k, entry in enumerate(committed[:n]):
            mine = known is not None and k < len(known) and _same_file(entry, known[k])
            if not (mine and _intact(folder, entry)):
                break
            entries.append(entry)
        for k in range(len(entries), n):
            rec = history[k]
            blob = _write_blob(
                folder, f"trial_{k:04d}", npz_bytes(_trial_arrays(state, k, rec), False)
            )
            record = {f: v for f, v in asdict(rec).items() if f not in _ARRAY_FIELDS}
            entries.append({**blob, "rows": int(np.sum(trial_of == k)), "record": record})
        gp = None
        if state["gp"] is not None:
            gp = _write_blob(folder, "gp", npz_bytes(state["gp"].to_arrays(), False))
        cost = state["cost"]
        if not callable(getattr(cost, "to_dict", None)):
            raise TypeError(f"cannot save a cost of type {type(cost).__name__}")
        m0 = state["m0"]
        manifest = {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "state_dim": int(state["state_dim"]),  # the raw state; the policy reads D + k
            "action_dim": int(state["policy"].action_dim),
            "settings": state["settings"],
            "policy": state["policy"].to_dict(),
            "cost": cost.to_dict(),
            "m0": None if m0 is None else np.asarray(m0).tolist(),
            "custom": state["custom"],
            "env": state.get("env"),  # the environment's spaces (absent before version 3's end)
            "gp": gp,
            "trials": entries,
        }
        write_json(folder / MANIFEST, manifest)  # the commit
        self.folder, self._key, self.trials = folder, key, entries
        self._manifest = _digest((folder / MANIFEST).read_bytes())
        keep = {e["file"] for e in entries} | ({gp["file"]} if gp else set())
        for f in folder.iterdir():
            if _OWNED.match(f.name) and f.name not in keep:
                with contextlib.suppress(OSError):
                    f.unlink()
        return folder

    @classmethod
    def read(cls, path: str | Path, settings: Collection[str]) -> tuple[Checkpoint, dict]:
        """The last committed save in the folder ``path``, checked: ``(checkpoint, state)``
        with the keys of :meth:`pegtutor.pilco.PILCO.state` (``settings`` must name every
        saved setting; the settings themselves are checked by the agent they rebuild)."""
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
        data = mpath.read_bytes()  # read once: its checksum is of the manifest the state is
        m = read_json(mpath, data)
        _need(
            isinstance(m, dict) and m.get("format") == CHECKPOINT_FORMAT,
            mpath,
            "not a PILCO checkpoint",
        )
        version = m.get("version")
        _need(
            version == CHECKPOINT_VERSION or version in RENAMED_SETTINGS,
            mpath,
            f"format version {version!r}; this pegtutor reads versions "
            f"{', '.join(map(str, sorted([*RENAMED_SETTINGS, CHECKPOINT_VERSION])))}",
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
            policy = Policy.from_dict(m["policy"])
            cost = cost_from_dict(m["cost"])
        except (KeyError, TypeError, ValueError) as err:
            raise DamagedFileError(mpath, f"the policy or cost cannot be rebuilt ({err})") from None
        saved = m["settings"]
        _need(isinstance(saved, dict) and "horizon" in saved, mpath, "the settings are missing")
        renamed = RENAMED_SETTINGS.get(version, {})
        saved = {renamed.get(k, k): v for k, v in saved.items()}
        angle_dims = tuple(saved.get("angle_dims") or ())
        Dp = D + len(angle_dims)  # what the policy and the GP read of a state
        _need(
            (policy.state_dim, policy.action_dim) == (Dp, F),
            mpath,
            f"the policy maps R^{policy.state_dim} -> R^{policy.action_dim}, the run has D={D} "
            f"({len(angle_dims)} angles), F={F}",
        )
        unknown = sorted(set(saved) - set(settings))
        _need(not unknown, mpath, f"unknown settings {unknown} (written by a newer pegtutor?)")

        trials = m["trials"]
        _need(isinstance(trials, list), mpath, "'trials' is not a list")
        X, Y, trial_of, history = [], [], [], []
        fields = set(TrialRecord.__dataclass_fields__) - set(_ARRAY_FIELDS)
        for k, entry in enumerate(trials):
            arrays = _read_blob(folder, entry, f"trial {k}", mpath)
            p = folder / entry["file"]
            rec = entry.get("record")
            _need(
                isinstance(rec, dict) and set(rec) == fields,
                mpath,
                f"trial {k}'s record is incomplete",
            )
            _need(rec["trial"] == k, mpath, f"trial {k}'s record says it is trial {rec['trial']}")
            for key in ("X", "Y", *_ARRAY_FIELDS):
                _need(key in arrays, p, f"the array {key!r} is missing")
            rows = entry.get("rows")
            x, y, states = arrays["X"], arrays["Y"], arrays["states"]
            _need(
                x.shape == (rows, Dp + F), p, f"X has shape {x.shape}, expected ({rows}, {Dp + F})"
            )
            _need(y.shape == (rows, D), p, f"Y has shape {y.shape}, expected ({rows}, {D})")
            _need(
                states.shape == (rows + 1, D),
                p,
                f"states has shape {states.shape}, expected ({rows + 1}, {D})",
            )
            _need(
                np.array_equal(y, states[1:] - states[:-1]), p, "Y is not the change of the states"
            )
            _need(
                np.allclose(x[:, :Dp], policy_input(states[:-1], angle_dims), rtol=0, atol=1e-12),
                p,
                "X does not start with the states",
            )
            X.append(x)
            Y.append(y)
            trial_of.append(np.full(rows, k, dtype=int))
            history.append(TrialRecord(**rec, **{f: arrays[f].tolist() for f in _ARRAY_FIELDS}))
        gp = None
        if m["gp"] is not None:
            arrays = _read_blob(folder, m["gp"], "the GP", mpath)
            try:
                model = SparseGP if "Xu" in arrays else GaussianProcess
                gp = model.from_arrays(arrays)
            except (KeyError, ValueError) as err:
                raise DamagedFileError(folder / m["gp"]["file"], f"not a GP ({err})") from None
            _need(
                (gp.n_inputs, gp.n_outputs) == (Dp + F, D),
                folder / m["gp"]["file"],
                f"the GP maps R^{gp.n_inputs} -> R^{gp.n_outputs}, expected R^{Dp + F} -> R^{D}",
            )
        m0 = None
        if m["m0"] is not None:
            try:
                m0 = np.array(m["m0"], dtype=float)
            except (TypeError, ValueError):
                m0 = None
            _need(
                m0 is not None and m0.shape == (D,),
                mpath,
                "the start state m0 is not a vector of length D",
            )
        given_mean = saved.get("start_mean") is not None
        _need(
            (m["m0"] is not None) if trials else (m["m0"] is None or given_mean),
            mpath,
            "the start state and the trials disagree",
        )
        state = {
            "settings": saved,
            "custom": m["custom"],
            "state_dim": D,
            "policy": policy,
            "cost": cost,
            "X": np.vstack(X) if trials else np.zeros((0, Dp + F)),
            "Y": np.vstack(Y) if trials else np.zeros((0, D)),
            "trial_of": np.concatenate(trial_of) if trials else np.zeros(0, dtype=int),
            "history": history,
            "gp": gp,
            "m0": m0,
            "env": m.get("env"),
        }
        checkpoint = cls()
        checkpoint.folder, checkpoint._key = folder, str(folder.resolve())
        checkpoint.trials = list(trials)
        checkpoint._loaded = True
        # the checksum of the bytes read above: another writer may have committed since, and
        # then this state is not the folder's (reading the manifest again here made a stale
        # state look current, and its save commit fewer trials than the folder held)
        checkpoint._manifest = _digest(data)
        return checkpoint, state
