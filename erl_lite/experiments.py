"""Cached training runs shared by the chapters, the figure command and the CLI.

A run is named by its method (``erl``, ``laprep`` or ``allo``), maze, prior, seed, budget
and config overrides. :func:`get_run` returns the stored result when the run
store has it and trains it otherwise; :func:`get_runs` does the same for many
runs at once, training the missing ones through an executor
(:mod:`erl_lite.executors`): by default in parallel processes with
:func:`run_parallel` (one torch thread each: two independent runs use two
cores better than one run on two threads), or as Ray tasks on a cluster
(``ERL_EXECUTOR=ray``). The evaluation curves of
:mod:`erl_lite.evaluate.protocol` go through the same :func:`run_parallel`.

Example::

    runs = get_runs([spec("erl", "umaze", seed=s) for s in range(3)])
    runs[0]["embedding"].shape  # (270, 2)
"""
from __future__ import annotations

import os
import platform
from pathlib import Path

from . import config as C
from .executors import get_executor, run_parallel  # noqa: F401 (run_parallel: the evaluation imports it from here)
from .runs import RunStore, load_result, save_result, source_fingerprint

METHODS = ("erl", "laprep", "allo")
PRESETS = {"erl": C.erl_preset, "laprep": C.laprep_preset, "allo": C.allo_preset}


def make_config(method: str, env: str, prior: str = "nonuniform", seed: int = 0,
                budget: str | None = None, **overrides):
    """The resolved config of a run: the per-maze preset at ``budget``, then ``overrides``."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known methods: {', '.join(METHODS)}")
    if method != "erl" and env in C.MUJOCO_ENVS:
        raise ValueError(f"--env {env} trains ERL only, got --method {method}")
    return PRESETS[method](env, C.get_budget(budget), prior=prior, seed=seed, **overrides)


def spec(method: str, env: str, prior: str = "nonuniform", seed: int = 0,
         budget: str | None = None, **overrides) -> dict:
    """A run's name as a plain dict (what :func:`get_runs` takes); the budget is resolved now."""
    return dict(method=method, env=env, prior=prior, seed=seed, budget=C.get_budget(budget), **overrides)


def run_id(s: dict, store: RunStore | None = None) -> str:
    """The run-store id (the directory name, e.g. ``erl-<hash>``) of the run a :func:`spec` names."""
    s = dict(s)
    method = s.pop("method")
    return (RunStore() if store is None else store).path(make_config(method, s.pop("env"), **s), method).name


def run_meta(method: str, budget: str, cfg, command: str | None = None) -> dict:
    """What ``config.json`` holds: method, budget, the full config, its deviations, provenance
    (``source``: the :func:`~erl_lite.runs.source_fingerprint` of the code that trained it)."""
    return {
        "method": method, "env": cfg.env, "budget": budget, "config": C.to_dict(cfg), "deviations": C.deviations(cfg),
        "command": command, "machine": f"{platform.machine()}, {platform.system()}, "
                                       f"python {platform.python_version()}, {os.cpu_count()} cores",
        "source": source_fingerprint(),
    }


def train(method: str, cfg, progress: bool = True, checkpoint=None, **kwargs) -> dict:
    """Train ``cfg`` with ``method``'s trainer and return its result dict (``kwargs``: :func:`erl_lite.erl.train`'s)."""
    if method == "erl":
        from .erl import train as train_erl
        return train_erl(cfg, progress=progress, checkpoint=checkpoint, **kwargs)
    if isinstance(cfg, C.MujocoERLConfig):
        raise ValueError(f"--env {cfg.env} trains ERL only, got --method {method}")
    if method == "allo":
        from .allo import train as train_allo
        return train_allo(cfg, progress=progress)
    from .laprep import train as train_laprep
    return train_laprep(cfg, progress=progress)


def get_run(method: str, env: str, prior: str = "nonuniform", seed: int = 0, budget: str | None = None,
            progress: bool = True, store: RunStore | None = None, **overrides) -> dict:
    """The result of a run (see :func:`erl_lite.runs.load_result`), trained only if not stored."""
    budget = C.get_budget(budget)
    cfg = make_config(method, env, prior, seed, budget, **overrides)
    store = RunStore() if store is None else store
    meta = run_meta(method, budget, cfg)  # before training: a config whose deviations fail, fails now

    def run(tmp):
        final = store.path(cfg, method)  # a killed run resumes from its checkpoint beside the store entry
        ckpt = final.with_name(final.name + ".ckpt") if method == "erl" else None
        save_result(train(method, cfg, progress, ckpt), tmp, meta)

    return load_result(store.get_or_run(cfg, run, kind=method))


def _worker(item):
    s, root = item
    s = dict(s)
    get_run(s.pop("method"), s.pop("env"), progress=False, store=RunStore(root), **s)
    return True


def get_runs(specs: list[dict], processes: int | None = None, progress: bool = True,
             store: RunStore | None = None, executor=None) -> list[dict]:
    """Results of many runs, in order; the missing ones are trained by ``executor``.

    Args:
        specs: dicts from :func:`spec`.
        processes: parallel training processes of the local executor (default
            :func:`erl_lite.executors.default_processes`); 1 trains in this process.
        progress: a bar over the runs (and over updates when training in this process).
        executor: where the missing runs train (:mod:`erl_lite.executors`); default
            :func:`erl_lite.executors.get_executor`: ``$ERL_EXECUTOR``, else local processes.
    """
    store = RunStore() if store is None else store
    cfgs = []
    for s in specs:
        s = dict(s)
        cfgs.append(make_config(s.pop("method"), s.pop("env"), **s))  # checks every spec first
    missing = [(s, cfg) for s, cfg in zip(specs, cfgs) if not store.has(cfg, kind=s["method"])]
    # longest first (by updates, then steps per update), so that the last workers finish together
    missing.sort(key=lambda m: (m[1].num_updates, m[1].num_walkers * m[1].horizon), reverse=True)
    if executor is None:
        if processes is None and all(s.get("budget") == "smoke" for s, _ in missing):
            processes = 1  # smoke runs take less time than starting a worker process
        executor = get_executor(processes=processes)
    # each worker writes its run into the store; on a cluster the store is storage every worker sees
    executor.map(_worker, [(s, store.root.absolute()) for s, _ in missing], progress=progress,
                 desc=f"training {len(missing)} runs")
    lost = [s for s, cfg in missing if not store.has(cfg, kind=s["method"])]
    if lost:
        raise RuntimeError(f"{len(lost)} of {len(missing)} runs trained by the {executor.name} executor are not in "
                           f"the run store {store.root.absolute()}: $ERL_RUN_DIR must be storage that every worker "
                           f"sees under the same path, with the same erl_lite source on every worker as in this process")
    out = []
    for s in specs:
        s = dict(s)
        out.append(get_run(s.pop("method"), s.pop("env"), progress=False, store=store, **s))
    return out


# the long AntMaze run the continuous-control chapter shows: Algorithm 1 with PPO for pi_low (the A2C-MC one,
# antmaze/erl-nonuniform-s0, stays beside it)
STORED_ANTMAZE_RUN = "antmaze/erl-ppo-s0"


def results_dir() -> Path | None:
    """The repository's ``results/`` (runs made by the CLI and committed, too long for the book's
    build), or None outside a checkout: an installed package does not carry them."""
    path = Path(__file__).resolve().parent.parent / "results"
    return path if path.is_dir() else None


def stored_run(name: str) -> dict | None:
    """The committed run ``results/<name>`` (with its ``provenance``), or None if it is not there."""
    import json

    root = results_dir()
    if root is None or not (root / name / "metrics.json").is_file():
        return None
    result = load_result(root / name)
    if (root / name / "provenance.json").is_file():
        result["provenance"] = json.loads((root / name / "provenance.json").read_text())
    return result


def stored_antmaze_run() -> dict | None:
    """The long AntMaze run committed under ``results/`` :data:`STORED_ANTMAZE_RUN`, or None."""
    return stored_run(STORED_ANTMAZE_RUN)
