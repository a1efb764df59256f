"""The run store: experiment results on disk, keyed by their full configuration.

A run's directory is ``<root>/<kind>-<hash>`` where the hash covers the
resolved config, the package version, the fingerprint of the package's source
(:func:`source_fingerprint`), the CPU kernels torch runs (:func:`kernels`: another instruction set
gives other floats, so a run trained under ``ATEN_CPU_CAPABILITY=default`` is not the native one)
and, for a layout file, the layout's text, so a
chapter that asks for a run another chapter already trained loads it instead of
training it again, and a change of the code that trains never loads a stale
result.

Writes are atomic: a run is written into a temporary sibling directory and
renamed into place only when complete, so a killed run never leaves a
half-written result that a later call would load. The ``COMPLETE`` marker,
written last, lists every file of the run with its size and sha256; a run whose
files no longer match (truncated, missing, changed) is damaged: it is moved to
``<root>/damaged/`` with a one-line warning and counts as absent, so it is
trained again and never loaded.

The root is ``$ERL_RUN_DIR`` if set, else ``~/.cache/erl_lite/runs``.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from .version import __version__
from .config import identity, to_dict

COMPLETE = "COMPLETE"  # marker file written last inside a finished run


def default_root() -> Path:
    """``$ERL_RUN_DIR``, else ``$XDG_CACHE_HOME/erl_lite/runs`` (``~/.cache`` by default)."""
    if os.environ.get("ERL_RUN_DIR"):
        return Path(os.environ["ERL_RUN_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / "erl_lite" / "runs"


# Parts of the package that never change a run's result: what presents results (figures, widgets,
# the scoreboard, the records shipped as package data and their reader), the CLI (it builds a
# config, which the key holds, and calls the trainers), the chapters' run specs (a spec is a config
# too) and where a run trains (executors: a run's result does not depend on it). Everything else counts.
NOT_FINGERPRINTED = ("__main__.py", "data", "executors.py", "figures", "progression.py", "pytest_plugin.py",
                     "provenance.py", "records.py", "scoreboard.py", "statements.py", "widgets.py",
                     # the verdicts: computed from stored runs when a chapter runs, never stored themselves
                     "evaluate/fig3.py", "evaluate/fig9_fig10.py", "evaluate/main_checks.py",
                     "evaluate/stability.py", "evaluate/verdict.py")
"""Top-level modules and folders, or paths under the package, whose code no stored run depends on"""
SOURCE_SUFFIXES = (".py", ".txt", ".json", ".xml")  # code and the data it reads (envs/maps/*.txt)


def _read_sources(root: Path) -> dict[str, bytes]:
    """{path relative to ``root``: bytes} of every file the fingerprint covers, in sorted order."""
    out = {}
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root)
        if (path.is_file() and path.suffix in SOURCE_SUFFIXES and rel.parts[0] not in NOT_FINGERPRINTED
                and rel.as_posix() not in NOT_FINGERPRINTED
                and not any(part.startswith(".") or part == "__pycache__" for part in rel.parts)):
            out[rel.as_posix()] = path.read_bytes()
    return out


# Read when this module is imported, with the rest of the package: the fingerprint describes the
# code this process runs, even if the files are edited while it runs (a notebook kernel).
_SOURCES = _read_sources(Path(__file__).resolve().parent)


def _without_docstrings(source: bytes, name: str) -> str:
    """The syntax tree of a module (``ast.dump``: no comments, no line numbers) without docstrings:
    every statement that is a bare string (module, class, function and field docstrings) is dropped."""
    tree = ast.parse(source, filename=name)
    for node in ast.walk(tree):
        for attr in ("body", "orelse", "finalbody"):
            body = getattr(node, attr, None)
            if isinstance(body, list) and body and isinstance(body[0], ast.stmt):
                kept = [s for s in body if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant)
                                                and isinstance(s.value.value, str))]
                setattr(node, attr, kept or [ast.Pass()])
    return ast.dump(tree)


@functools.lru_cache(maxsize=None)
def source_fingerprint() -> str:
    """16 hex digits of sha256 over the package's source that training and evaluation run.

    Covered: every module of ``erl_lite`` and the data files it reads (the maze maps), except
    :data:`NOT_FINGERPRINTED`. The whole package rather than the modules a run imports: imports
    happen inside functions and through names (a maze, a method, an agent), so an import graph is
    no reliable record of what a run executed, and a module added later counts until someone names
    it in :data:`NOT_FINGERPRINTED` (a needless retraining is the safe failure, a stale result is
    not). A module counts as its syntax tree without docstrings (:func:`_without_docstrings`), so an
    edit of a comment, a docstring or the layout of the code keeps the stored runs, and any other
    edit (a constant, an operation) retrains them. The tree depends on the Python version's parser,
    so another Python may retrain (never load a stale run). The files are read once, when
    :mod:`erl_lite.runs` is imported; the hash is computed once per process, at the first call.
    """
    digest = hashlib.sha256()
    for name, data in _SOURCES.items():
        code = _without_docstrings(data, name).encode() if name.endswith(".py") else data
        digest.update(f"{name}\0{len(code)}\0".encode())
        digest.update(code)
    return digest.hexdigest()[:16]


def kernels() -> str:
    """The CPU capability torch's kernels run with: ``AVX2``, ``AVX512``, ... natively, ``DEFAULT`` under
    ``ATEN_CPU_CAPABILITY=default`` (the non-vectorised kernels, whose ``tanh`` gives other bits)."""
    import torch

    return torch.backends.cpu.get_cpu_capability()


def config_hash(cfg) -> str:
    """16 hex digits of sha256 over the config (as JSON, sorted keys), the package version, the
    :func:`source_fingerprint`, the :func:`kernels` and, when the config's ``env`` is a layout file,
    the layout's text."""
    payload = {"config": identity(cfg), "version": __version__, "source": source_fingerprint(),
               "kernels": kernels()}
    env = getattr(cfg, "env", None)
    if isinstance(env, str) and not _builtin_maze(env) and os.path.isfile(env):
        payload["layout"] = Path(env).read_text()
    payload = json.dumps(payload, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def _builtin_maze(env: str) -> bool:
    from .config import MUJOCO_ENVS
    from .envs.gridworld import MAP_NAMES

    return env in MUJOCO_ENVS or env.lower().replace("-", "").replace("_", "") in MAP_NAMES


class RunStore:
    """Directory of finished runs, one sub-directory per configuration."""

    def __init__(self, root: str | os.PathLike | None = None):
        self.root = Path(root) if root is not None else default_root()

    def path(self, cfg, kind: str = "run") -> Path:
        """Where the run of ``cfg`` lives (whether or not it exists yet)."""
        return self.root / f"{kind}-{config_hash(cfg)}"

    def has(self, cfg, kind: str = "run") -> bool:
        """True when a complete, undamaged run of ``cfg`` is stored.

        A damaged run (:func:`damage`) is moved to ``<root>/damaged/`` with a one-line
        ``RuntimeWarning`` naming its directory and what is wrong, and counts as absent: the
        caller trains it again and nobody loads it. Moving it aside, rather than raising, because
        the store is a cache: the one fix is to train the run again, which is what the caller was
        about to do for a missing run; the damaged files are kept for a look at what broke them.
        """
        final = self.path(cfg, kind)
        if not (final / COMPLETE).is_file():
            return False
        reason = damage(final)
        if reason is None:
            return True
        aside = self.root / "damaged" / f"{final.name}.{time.strftime('%Y%m%dT%H%M%S')}.{os.getpid()}"
        aside.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.replace(final, aside)
        except FileNotFoundError:  # another process moved it first
            return False
        warnings.warn(f"damaged run {final} ({reason}): moved to {aside}, training it again",
                      RuntimeWarning, stacklevel=2)
        return False

    def get_or_run(self, cfg, run: Callable[[Path], None], kind: str = "run") -> Path:
        """The directory of the run of ``cfg``, calling ``run(tmp_dir)`` to make it if absent.

        ``run`` writes its files into the directory it is given; that directory
        becomes the stored run only if ``run`` returns without raising.
        """
        final = self.path(cfg, kind)
        if self.has(cfg, kind):
            return final
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=self.root))
        try:
            run(tmp)
            if not (tmp / "config.json").exists():
                write_json(tmp / "config.json", to_dict(cfg))
            write_json(tmp / COMPLETE, {"version": __version__, "source": source_fingerprint(),
                                        "files": _manifest(tmp)})
            if final.exists():
                if self.has(cfg, kind):  # another process finished the same run meanwhile: keep its
                    shutil.rmtree(tmp, ignore_errors=True)
                    return final
                shutil.rmtree(final)  # an incomplete leftover: replace it
            try:
                os.replace(tmp, final)
            except OSError:  # another process finished the same run first
                if not self.has(cfg, kind):
                    raise
                shutil.rmtree(tmp, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return final


def _manifest(path: Path) -> dict:
    """{file name: {bytes, sha256}} of every file under ``path`` but the marker."""
    return {f.relative_to(path).as_posix(): {"bytes": f.stat().st_size,
                                              "sha256": hashlib.sha256(f.read_bytes()).hexdigest()}
            for f in sorted(path.rglob("*")) if f.is_file() and f.name != COMPLETE}


def damage(path: str | os.PathLike) -> str | None:
    """What is wrong with the stored run in ``path`` (a file missing, truncated or changed since
    its ``COMPLETE`` marker listed it), or None when every file matches the marker."""
    path = Path(path)
    try:
        files = json.loads((path / COMPLETE).read_text())["files"]
        files = {str(name): (int(want["bytes"]), str(want["sha256"])) for name, want in files.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return f"its {COMPLETE} marker has no readable file list"
    for name, (size_stored, sha256) in files.items():
        f = path / name
        if not f.is_file():
            return f"{name} is missing"
        size = f.stat().st_size
        if size != size_stored:
            return f"{name} has {size} bytes, {size_stored} when stored"
        if hashlib.sha256(f.read_bytes()).hexdigest() != sha256:
            return f"{name} changed since it was stored (sha256 differs)"
    return None


def write_json(path: str | os.PathLike, obj) -> None:
    """Write ``obj`` as JSON atomically (temporary file in the same directory, then rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f, indent=2, sort_keys=True)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# --- the files of a training run (the contract of `python -m erl_lite train`) ---
RESULT_FILES = ("config.json", "embedding.npy", "snapshots.npz", "history.json", "metrics.json")
MUJOCO_RESULT_FILES = ("config.json", "embedding_grid.npz", "snapshots.npz", "history.json", "metrics.json",
                       "networks.pt")


def save_result(result: dict, out: str | os.PathLike, config: dict) -> None:
    """Write a training result into ``out``: the five files of :data:`RESULT_FILES`
    (a MuJoCo maze's result, with ``grid_xy``: :data:`MUJOCO_RESULT_FILES`).

    Args:
        result: dict from a ``train`` function with ``embedding`` [n_states, d] (or [M, d] on
            ``grid_xy`` [M, 2]), ``snapshot_updates`` [S], ``snapshots`` [S, n_states or M, d],
            ``history`` (list of dicts), ``metrics`` (dict) and, for a MuJoCo maze,
            ``trajectories`` [N, K+1, 2] of the last batch.
        config: what ``config.json`` holds (the resolved config and its deviations).
    Every file is written atomically. ``embedding_grid.npz`` holds ``xy`` [M, 2] and ``phi`` [M, d].
    """
    snaps = dict(updates=np.asarray(result["snapshot_updates"], np.int64),
                 embeddings=np.asarray(result["snapshots"], np.float32))
    if "grid_xy" in result:
        snaps["trajectories"] = np.asarray(result["trajectories"], np.float16)
        arrays = {"embedding_grid.npz": dict(xy=np.asarray(result["grid_xy"], np.float32),
                                             phi=np.asarray(result["embedding"], np.float32))}
        if "networks" in result:  # the frozen skills of Figures 7 and 8
            out = Path(out)
            out.mkdir(parents=True, exist_ok=True)
            _atomic_save(out / "networks.pt", lambda f: torch.save(result["networks"], f))
    else:
        arrays = {"embedding.npy": np.asarray(result["embedding"], np.float32)}
    save_files(out, config, result["history"], result["metrics"], {**arrays, "snapshots.npz": snaps})


def save_files(out: str | os.PathLike, config: dict, history: list, metrics: dict, arrays: dict) -> None:
    """Write a run's files into ``out``, each atomically: ``config.json``, the ``arrays``,
    ``history.json`` and ``metrics.json``.

    Args:
        arrays: {file name: array} for a ``.npy`` file, or {file name: {key: array}}
            for a compressed ``.npz`` file.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", config)
    for name, value in arrays.items():
        if isinstance(value, dict):
            _atomic_save(out / name, lambda f, v=value: np.savez_compressed(f, **v))
        else:
            _atomic_save(out / name, lambda f, v=value: np.save(f, v))
    write_json(out / "history.json", to_plain(history))
    write_json(out / "metrics.json", to_plain(metrics))


def load_result(path: str | os.PathLike) -> dict:
    """Read back what :func:`save_result` wrote (the same keys, plus ``config``)."""
    path = Path(path)
    out = {"config": json.loads((path / "config.json").read_text()),
           "history": json.loads((path / "history.json").read_text()),
           "metrics": json.loads((path / "metrics.json").read_text())}
    with np.load(path / "snapshots.npz") as snaps:
        out.update(snapshot_updates=snaps["updates"], snapshots=snaps["embeddings"])
        if "trajectories" in snaps:
            out["trajectories"] = snaps["trajectories"].astype(np.float32)
    if (path / "embedding_grid.npz").is_file():
        with np.load(path / "embedding_grid.npz") as grid:
            out.update(grid_xy=grid["xy"], embedding=grid["phi"])
        if (path / "networks.pt").is_file():
            out["networks"] = torch.load(path / "networks.pt", weights_only=True)
    else:
        out["embedding"] = np.load(path / "embedding.npy")
    return out


def history_array(result: dict, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(updates [T], values [T]) of one column of a result's ``history`` (T logged rows)."""
    rows = result["history"]
    return np.array([r["update"] for r in rows]), np.array([r[key] for r in rows], float)


def _atomic_save(path: Path, save: Callable) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            save(f)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def to_plain(obj):
    """numpy scalars and arrays inside dicts and lists, as plain Python for JSON."""
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj
