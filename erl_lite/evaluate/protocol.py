"""The evaluation protocol of Figures 4 and 5: which representations, how they are fed, cached curves.

Four representations are compared on each maze, as in the paper's Figure 4:
ours (``erl``, learned under the non-uniform prior), Lap-rep under the same
non-uniform prior with d = 2 (``laprep``) and d = 3 (``laprep-d3``), and Lap-rep
under the uniform prior (``laprep-uniform``, the paper's dashed reference); and a
fifth the paper could not have: ALLO (Gomez et al., 2024; :mod:`erl_lite.allo`)
under the same non-uniform prior with d = 2 (``allo``: its two smallest non-constant
eigenvector estimates, the constant output left out), the stronger Laplacian baseline.

Every representation is standardised before an agent sees it (each feature
to zero mean and unit variance over the states, every state weighted equally;
:func:`normalize`). The methods learn features on very different scales
(Lap-rep's are eigenvector-like, about ``1/sqrt(n_states)``; ours a few units),
and the critic's and the trunk's Adam steps act on the weights, so an
unnormalised comparison would partly compare feature scales. Standardising is
an affine map of each feature, so the span of ``[phi, 1]`` (what a linear
critic can represent, and the R^2 of V*) is unchanged.

Evaluation curves are cached in the run store like representations: the
:class:`~erl_lite.evaluate.task.EvalConfig` names the representation by its
run-store id, which covers the representation's whole config and the package
version, so a retrained representation gets new curves. Missing curves are
trained together, the agents of one maze and kind as one batched computation
(:func:`erl_lite.evaluate.task.train_agents`: each curve is the one its agent
would have alone, bit for bit), in as many groups as there are parallel processes
(:func:`erl_lite.experiments.run_parallel`: spawn, one torch thread each).

Example::

    curves = get_curves("lfa", envs=("umaze",), budget="smoke")
    curves["umaze", "erl"][0]["return"]  # learning curve of seed 0
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch

from .. import config as C
from ..experiments import committed_run, config_of, get_runs, run_id, run_parallel, spec
from ..envs.gridworld import GridWorld
from ..runs import RunStore, write_json
from .control import DeepAgent
from .lfa import LinearCriticAgent, value_fit_r2
from .task import EvalConfig, batch_key, eval_preset, goal_state, train_agents

# name -> the representation run (experiments.spec arguments) it stands for.
REPRESENTATIONS = {
    "erl": dict(method="erl", prior="nonuniform"),
    "laprep": dict(method="laprep", prior="nonuniform"),
    "laprep-d3": dict(method="laprep", prior="nonuniform", dim=3),
    "laprep-uniform": dict(method="laprep", prior="uniform"),
    "allo": dict(method="allo", prior="nonuniform", dim=2),
}
LABELS = {
    "erl": r"ours (non-uniform, d=2)",
    "laprep": r"Lap-rep (non-uniform, d=2)",
    "laprep-d3": r"Lap-rep (non-uniform, d=3)",
    "laprep-uniform": r"Lap-rep (uniform, d=2)",
    "allo": r"ALLO (non-uniform, d=2)",
}
ENVS = ("umaze", "tmaze", "fourrooms")
CURVE_KEYS = ("episodes", "return", "success", "steps", "value_loss", "entropy", "values")


def normalize(embedding: np.ndarray, how: str = "standardize") -> np.ndarray:
    """The features an agent sees: embedding [n_states, d] -> [n_states, d] float32.

    ``standardize``: each feature minus its mean over the states, divided by its
    standard deviation (a constant feature becomes 0). ``none``: unchanged.
    """
    x = np.asarray(embedding, dtype=np.float64)
    if how == "none":
        return x.astype(np.float32)
    if how != "standardize":
        raise ValueError(f"normalize must be standardize or none, got {how!r}")
    std = x.std(0)
    return ((x - x.mean(0)) / np.where(std > 0, std, 1.0)).astype(np.float32)


def make_agent(cfg: EvalConfig, features: np.ndarray) -> torch.nn.Module:
    """The agent of ``cfg.agent`` on ``features`` [n_states, d], weights drawn from ``cfg.seed``."""
    gen = torch.Generator().manual_seed(cfg.seed)
    cls = LinearCriticAgent if cfg.agent == "lfa" else DeepAgent
    return cls(features, hidden=cfg.hidden, generator=gen)


def evaluate_together(cfgs: list[EvalConfig], embeddings: list[np.ndarray], progress: bool = False) -> list[dict]:
    """Train the agents of ``cfgs`` on their ``embeddings`` ([n_states, d] each, normalised here) together
    (:func:`erl_lite.evaluate.task.train_agents`); their learning curves, each the one it would have alone.

    The configs differ at most in seed and representation, and the embeddings share d.
    """
    env = GridWorld.load(cfgs[0].env)
    for cfg, embedding in zip(cfgs, embeddings):
        if embedding.shape[0] != env.n_states:
            raise ValueError(f"embedding has {embedding.shape[0]} rows, {cfg.env} has {env.n_states} states")
    torch.manual_seed(cfgs[0].seed)  # nothing should draw from it; belt and braces for reproducibility
    agents = [make_agent(cfg, normalize(embedding, cfg.normalize)) for cfg, embedding in zip(cfgs, embeddings)]
    return train_agents(agents, env, cfgs, progress=progress)


def evaluate(cfg: EvalConfig, embedding: np.ndarray, progress: bool = False) -> dict:
    """Train the agent of ``cfg`` on ``embedding`` [n_states, d] (normalised here); its learning curve."""
    return evaluate_together([cfg], [embedding], progress)[0]


def store_curves(cfgs: list[EvalConfig], embeddings: list[np.ndarray], store: RunStore,
                 progress: bool = False) -> None:
    """Compute the curves of ``cfgs`` the run store lacks, together, and store each (kind ``eval-<agent>``)."""
    todo = [(cfg, emb) for cfg, emb in zip(cfgs, embeddings) if not store.has(cfg, kind=f"eval-{cfg.agent}")]
    if not todo:
        return
    curves = evaluate_together([c for c, _ in todo], [e for _, e in todo], progress=progress)
    for (cfg, _), curve in zip(todo, curves):
        def run(tmp: Path, curve=curve, cfg=cfg):
            np.savez_compressed(tmp / "curve.npz", **{k: np.asarray(curve[k]) for k in CURVE_KEYS})
            write_json(tmp / "config.json", C.to_dict(cfg))
            write_json(tmp / "metrics.json", {"wall_s": float(curve["wall_s"]),
                                              "final_return": float(np.mean(curve["return"][-10:]))})

        store.get_or_run(cfg, run, kind=f"eval-{cfg.agent}")


def get_curve(cfg: EvalConfig, embedding: np.ndarray, store: RunStore | None = None,
              progress: bool = False) -> dict:
    """The learning curve of ``cfg`` from the run store, computed (and stored) only if absent."""
    store = RunStore() if store is None else store
    store_curves([cfg], [embedding], store, progress=progress)
    path = store.path(cfg, kind=f"eval-{cfg.agent}")
    with np.load(path / "curve.npz") as f:
        out = {k: f[k] for k in CURVE_KEYS}
    out["wall_s"] = json.loads((path / "metrics.json").read_text())["wall_s"]
    return out


def store_curves_job(item: tuple) -> bool:
    """:func:`store_curves` of ``(cfgs, embeddings, run-store root)``: one job of :func:`run_parallel`."""
    cfgs, embeddings, root = item
    store_curves(cfgs, embeddings, RunStore(root))
    return True


def batches_of(items: list[tuple], processes: int | None = None) -> list[tuple]:
    """The missing curves [(cfg, embedding)] as groups that train together: the same batch key
    (:func:`~erl_lite.evaluate.task.batch_key`) and d, each group cut into at most ``processes``
    (default :func:`~erl_lite.executors.default_processes`) nearly equal parts so that every worker
    has one to train. Returns [(cfgs, embeddings)]."""
    from ..executors import default_processes

    processes = default_processes() if processes is None else processes
    groups: dict = {}
    for cfg, emb in items:
        groups.setdefault((batch_key(cfg), np.shape(emb)[1]), []).append((cfg, emb))
    out = []
    for group in groups.values():
        for part in np.array_split(np.arange(len(group)), min(len(group), max(1, processes))):
            out.append(([group[i][0] for i in part], [group[i][1] for i in part]))
    return out


def committed_stored(pattern: str | None, s: dict) -> tuple[str, np.ndarray] | None:
    """The committed run ``results/<pattern>`` (``{env}`` and ``{seed}`` filled in from ``s``) of the run
    ``s`` (a :func:`~erl_lite.experiments.spec`), as (its id, its embedding), or None if there is none
    with ``s``'s config (:func:`~erl_lite.experiments.committed_run`). The id names the run and the
    embedding's bytes, so that a committed run trained again gets new curves."""
    if pattern is None:
        return None
    name = pattern.format(env=s["env"], seed=s["seed"])
    run = committed_run(name, s["method"], config_of(s))
    if run is None:
        return None
    emb = run["embedding"]
    return f"results/{name}@{hashlib.sha256(emb.tobytes()).hexdigest()[:16]}", emb


def get_curves(agent: str, envs=ENVS, representations=tuple(REPRESENTATIONS), seeds=None,
               budget: str | None = None, processes: int | None = None, progress: bool = True,
               store: RunStore | None = None, **overrides) -> dict:
    """Learning curves of ``agent`` for every (maze, representation, seed), from the run store.

    The representations are fetched (trained if missing) with
    :func:`erl_lite.experiments.get_runs`; missing curves are trained together
    (:func:`batches_of`: one group per maze and d, cut into ``processes`` parts).

    Args:
        agent: ``lfa`` (Figure 4) or ``control`` (Figure 5).
        representations: names of :data:`REPRESENTATIONS`, or a dict {name: spec arguments} of
            representations of one's own (e.g. ``{"laprep-long": dict(method="laprep",
            prior="nonuniform", num_updates=8000)}``). A ``stored`` argument (e.g.
            ``"laprep_long/{env}/seed-{seed}"``) reads each run from ``results/`` where the
            committed run has the spec's config (:func:`committed_stored`), and trains the rest.
        seeds: seeds of both the representation and the agent (default: the budget's, 2 at smoke, 5 otherwise).
        overrides: EvalConfig fields (e.g. ``num_batches=50``, ``start="s0"``).
    Returns:
        {(env, representation): [curve dict per seed]}, each curve with the keys of
        :func:`erl_lite.evaluate.task.train_agent` plus ``embedding``, ``r2`` (V* fit) and ``config``.
    """
    budget = C.get_budget(budget)
    store = RunStore() if store is None else store
    seeds = range(C.EVAL_BUDGET_SEEDS[budget]) if seeds is None else seeds
    if processes is None and budget == "smoke":
        processes = 1  # smoke runs take milliseconds; starting a process (importing torch) takes seconds
    reps = (dict(representations) if isinstance(representations, dict)
            else {r: REPRESENTATIONS[r] for r in representations})
    keys = [(e, r, s) for e in envs for r in reps for s in seeds]
    specs = [spec(env=e, seed=s, budget=budget, **{k: v for k, v in reps[r].items() if k != "stored"})
             for e, r, s in keys]
    # a representation with "stored" is read from results/ where the committed run has the spec's config
    committed = [committed_stored(reps[r].get("stored"), sp) for (_, r, _), sp in zip(keys, specs)]
    to_train = [sp for sp, c in zip(specs, committed) if c is None]
    trained = iter(get_runs(to_train, processes=processes, progress=progress, store=store) if to_train else [])
    items = []
    for (e, r, s), sp, c in zip(keys, specs, committed):
        name, emb = c if c is not None else (run_id(sp, store), next(trained)["embedding"])
        cfg = eval_preset(agent, e, budget, representation=name, seed=s, **overrides)
        items.append((cfg, emb))
    missing = [(cfg, emb) for cfg, emb in items if not store.has(cfg, kind=f"eval-{agent}")]
    run_parallel(store_curves_job, [(cfgs, embs, store.root) for cfgs, embs in batches_of(missing, processes)], processes,
                 progress, desc=f"{agent}: {len(missing)} evaluation runs")
    out: dict = {}
    for (e, r, s), (cfg, emb) in zip(keys, items):
        curve = get_curve(cfg, emb, store)
        env = GridWorld.load(e)
        curve.update(embedding=emb, config=cfg,
                     r2=value_fit_r2(emb, env, goal_state(env, cfg.goal), cfg.gamma))
        out.setdefault((e, r), []).append(curve)
    return out


def final_returns(curves: list[dict], key: str = "return", fraction: float = 0.1) -> np.ndarray:
    """Per seed, the mean of ``key`` over the last ``fraction`` of the batches: [num_seeds]."""
    out = []
    for c in curves:
        k = max(1, int(round(fraction * len(c[key]))))
        out.append(float(np.mean(c[key][-k:])))
    return np.array(out)


def compare(curves: dict, env: str, a: str, b: str, key: str = "return", fraction: float = 0.1) -> dict:
    """Final return of representation ``a`` against ``b`` on ``env``, over seeds.

    The final return of a seed is the mean of ``key`` over the last ``fraction``
    of the batches (:func:`final_returns`); ``fraction=1`` compares the mean over
    the whole of training instead (the area under the learning curve, a measure
    of learning speed).

    ``ci95`` is the 95% percentile-bootstrap interval of the difference of the seed
    means, each set of seeds resampled on its own
    (:func:`erl_lite.evaluate.verdict.difference_verdict`); ``a`` is ``above``
    (``below``) ``b`` when the interval lies above (below) 0, ``within`` when it
    holds 0 (``seeds_needed``: seeds per set at which the measured spreads would
    decide). ``spread`` is the larger of the two seed standard deviations.
    """
    from .verdict import FAILS, REPRODUCES, difference_verdict

    fa, fb = final_returns(curves[env, a], key, fraction), final_returns(curves[env, b], key, fraction)
    v = difference_verdict(fa, fb)
    sa = float(fa.std(ddof=1)) if len(fa) > 1 else 0.0
    sb = float(fb.std(ddof=1)) if len(fb) > 1 else 0.0
    verdict = "above" if v.status == REPRODUCES else "below" if v.status == FAILS else "within"
    return dict(a=a, b=b, env=env, mean_a=float(fa.mean()), mean_b=float(fb.mean()), std_a=sa, std_b=sb,
                diff=v.estimate, spread=max(sa, sb), ci95=(v.low, v.high), verdict=verdict,
                seeds_needed=v.seeds_needed, seeds=(len(fa), len(fb)))
