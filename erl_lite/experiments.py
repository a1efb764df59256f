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

Missing runs train in jobs (:func:`jobs_of`). Gridworld ERL runs that differ only in their seed
train together, as one batched computation (:func:`erl_lite.seeds_together.train_seeds`); a run
trained alone goes through the same trainer, and a seed's result does not depend on the seeds
beside it, bit for bit, so a stored run is the same whichever call trained it. Lap-rep and ALLO
runs of one length and horizon train in one loop (:func:`erl_lite.laprep.fit_together`, each
run bit for bit what it is alone). The MuJoCo runs train one at a time.

Example::

    runs = get_runs([spec("erl", "umaze", seed=s) for s in range(3)])
    runs[0]["embedding"].shape  # (270, 2)
"""
from __future__ import annotations

import os
import platform
from pathlib import Path

from . import config as C
from .executors import default_processes, get_executor, run_parallel  # noqa: F401 (run_parallel: for the evaluation)
from .runs import RunStore, config_hash, load_result, save_result, source_fingerprint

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


def config_of(s: dict):
    """The resolved config of the run a :func:`spec` names (:func:`make_config` of its arguments)."""
    s = dict(s)
    return make_config(s.pop("method"), s.pop("env"), **s)


def run_of(s: dict, store: RunStore, progress: bool = False) -> dict:
    """:func:`get_run` of the run a :func:`spec` names."""
    s = dict(s)
    return get_run(s.pop("method"), s.pop("env"), progress=progress, store=store, **s)


def run_id(s: dict, store: RunStore | None = None) -> str:
    """The run-store id (the directory name, e.g. ``erl-<hash>``) of the run a :func:`spec` names."""
    return (RunStore() if store is None else store).path(config_of(s), s["method"]).name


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


def together_key(method: str, cfg) -> str | None:
    """Runs with the same key train together: the gridworld ERL configs that are equal but for their
    seed (:func:`erl_lite.seeds_together.train_seeds`), and the Lap-rep and ALLO runs of the same
    length and horizon (:func:`erl_lite.laprep.fit_together`). None for a run that trains alone."""
    if method in ("laprep", "allo"):
        return f"walks-{cfg.num_updates}-{cfg.horizon}"
    if method != "erl" or type(cfg) is not C.ERLConfig:
        return None
    return config_hash(C.replace(cfg, seed=0))


def get_run(method: str, env: str, prior: str = "nonuniform", seed: int = 0, budget: str | None = None,
            progress: bool = True, store: RunStore | None = None, **overrides) -> dict:
    """The result of a run (see :func:`erl_lite.runs.load_result`), trained only if not stored."""
    budget = C.get_budget(budget)
    cfg = make_config(method, env, prior, seed, budget, **overrides)
    store = RunStore() if store is None else store
    if method == "erl" and together_key(method, cfg) is not None:  # the trainer of gridworld ERL runs
        store_together([method], [cfg], [budget], store, progress)  # trained together, for one seed
        return load_result(store.path(cfg, method))
    meta = run_meta(method, budget, cfg)  # before training: a config whose deviations fail, fails now

    def run(tmp):
        final = store.path(cfg, method)  # a killed run resumes from its checkpoint beside the store entry
        ckpt = final.with_name(final.name + ".ckpt") if method == "erl" else None
        save_result(train(method, cfg, progress, ckpt), tmp, meta)

    return load_result(store.get_or_run(cfg, run, kind=method))


def train_together(methods: list[str], cfgs: list, progress: bool = True) -> list[dict]:
    """The results of runs of one :func:`together_key`, trained together, in order: each the one its
    config gives alone, bit for bit (:func:`erl_lite.seeds_together.train_seeds` for ERL,
    :func:`erl_lite.laprep.fit_together` for Lap-rep and ALLO)."""
    if len({together_key(m, c) for m, c in zip(methods, cfgs)} | {None}) != 2:
        raise ValueError("runs that train together need one together_key: gridworld ERL configs equal but for "
                         "their seed, or Lap-rep and ALLO runs of one num_updates and horizon")
    if methods[0] == "erl":
        from .seeds_together import train_seeds
        return train_seeds(cfgs, progress=progress)
    from .allo import AlloObjective
    from .laprep import LapRepObjective, fit_together
    names = sorted({"Lap-rep" if m == "laprep" else "ALLO" for m in methods})
    return fit_together(cfgs, [AlloObjective if m == "allo" else LapRepObjective for m in methods],
                        progress, f"{' and '.join(names)}, {', '.join(sorted({Path(c.env).stem for c in cfgs}))}")


def store_together(methods: list[str], cfgs: list, budgets: list[str], store: RunStore,
                   progress: bool = True) -> None:
    """Train the runs ``cfgs`` of one :func:`together_key` together and store each; the runs the store
    already has are left out. Each stored run is the one its config gives alone, bit for bit."""
    todo = [(m, c, b) for m, c, b in zip(methods, cfgs, budgets) if not store.has(c, kind=m)]
    if not todo:
        return
    metas = [run_meta(m, b, c) for m, c, b in todo]  # before training: a config whose deviations fail, fails now
    results = train_together([m for m, _, _ in todo], [c for _, c, _ in todo], progress)
    for (method, cfg, _), meta, result in zip(todo, metas, results):
        store.get_or_run(cfg, lambda tmp, r=result, m=meta: save_result(r, tmp, m), kind=method)


# per seed, 3 and 5 ERL seeds together cost the same (0.70 of a run alone, benchmarks/seeds_together.py),
# 5 Lap-rep or ALLO runs 0.7-0.8 (benchmarks/laprep_together.py): more in one job would only take
# them away from the other workers (on a cluster, one CPU a job)
MAX_TOGETHER = 5


def jobs_of(missing: list[tuple], processes: int) -> list[list[tuple]]:
    """The missing runs [(spec, cfg)] as training jobs, longest first.

    The runs of one :func:`together_key` form jobs of at most :data:`MAX_TOGETHER` runs (trained
    together), every other run a job of its own; while there are fewer jobs than ``processes``, the
    largest job is cut in two, so that every worker has one. A job's cost is taken as its updates
    x (0.3 + 0.7 x its runs), the cost of runs trained together (``benchmarks/seeds_together.py``,
    ``benchmarks/laprep_together.py``: about 0.7 of a run alone per run)."""
    groups: dict = {}
    for i, (s, cfg) in enumerate(missing):
        key = together_key(s["method"], cfg)
        groups.setdefault(i if key is None else key, []).append((s, cfg))
    jobs = [g[i:i + MAX_TOGETHER] for g in groups.values() for i in range(0, len(g), MAX_TOGETHER)]
    while len(jobs) < processes and max(len(j) for j in jobs) > 1:
        big = max(jobs, key=len)
        jobs.remove(big)
        jobs += [big[:(len(big) + 1) // 2], big[(len(big) + 1) // 2:]]
    cfg_of = lambda job: job[0][1]  # noqa: E731
    jobs.sort(key=lambda j: (cfg_of(j).num_updates * (0.3 + 0.7 * len(j)),
                             cfg_of(j).num_walkers * cfg_of(j).horizon), reverse=True)
    return jobs


def _worker(item):
    job, root = item
    store = RunStore(root)
    if len(job) == 1:
        run_of(job[0], store)
        return True
    store_together([s["method"] for s in job], [config_of(s) for s in job], [s["budget"] for s in job], store,
                   progress=False)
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
    cfgs = [config_of(s) for s in specs]  # checks every spec first
    missing, seen = [], set()
    for s, cfg in zip(specs, cfgs):
        path = store.path(cfg, s["method"])
        if path not in seen and not store.has(cfg, kind=s["method"]):
            seen.add(path)
            missing.append((s, cfg))
    if executor is None:
        if processes is None and all(s.get("budget") == "smoke" for s, _ in missing):
            processes = 1  # smoke runs take less time than starting a worker process
        executor = get_executor(processes=processes)
    # one job per group of seeds trained together (longest first, so that the last workers finish
    # together); each worker writes its runs into the store: on a cluster, storage every worker sees
    width = getattr(executor, "processes", 1)  # the local executor's processes; one for Ray (a job per group)
    jobs = jobs_of(missing, default_processes() if width is None else width) if missing else []
    executor.map(_worker, [([s for s, _ in job], store.root.absolute()) for job in jobs], progress=progress,
                 desc=f"training {len(missing)} runs")
    lost = [s for s, cfg in missing if not store.has(cfg, kind=s["method"])]
    if lost:
        raise RuntimeError(f"{len(lost)} of {len(missing)} runs trained by the {executor.name} executor are not in "
                           f"the run store {store.root.absolute()}: $ERL_RUN_DIR must be storage that every worker "
                           f"sees under the same path, with the same erl_lite source on every worker as in this process")
    return [run_of(s, store) for s in specs]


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


def committed_run(name: str, method: str, cfg) -> dict | None:
    """The committed run ``results/<name>`` if it is a ``method`` run of ``cfg`` (its ``config.json``,
    :func:`erl_lite.config.same_run`), else None: a change of the preset, the budget or an override is
    never answered by a stored run of another config."""
    result = stored_run(name)
    if result is None or result["config"].get("method") != method or not C.same_run(result["config"].get("config", {}), cfg):
        return None
    return result


def stored_antmaze_run() -> dict | None:
    """The long AntMaze run committed under ``results/`` :data:`STORED_ANTMAZE_RUN`, or None."""
    return stored_run(STORED_ANTMAZE_RUN)
