"""The runs of the progression and ablation chapters, and the numbers read from one run.

Every run comes from :func:`erl_lite.experiments.get_runs`:

* :func:`progression_specs`: the default runs ``spec("erl", maze, seed=s)``, seeds
  0-4 (:data:`SEEDS`) on the three mazes (Figure 3; shared with the evaluation chapters);
* :func:`ablation_specs`: ``boredom_weight=0`` in the non-uniform prior (Figure 9)
  and in the uniform prior (Figure 10), with :data:`ABLATION_SEEDS` (3 seeds on the
  U-maze, 1 on the others, to fit the book's time budget).

Per run, :func:`snapshot_table` and :func:`final_numbers` (with
:func:`erl_lite.metrics.reach_so_far`) read the history and the snapshots: the
numbers that Figures 3, 9 and 10 plot and return as data
(:mod:`erl_lite.figures.fig3`, :mod:`erl_lite.figures.fig9_fig10`).
"""
from __future__ import annotations

import numpy as np

from .envs.gridworld import GridWorld
from .experiments import spec
from .metrics import dynamics_rank, reach_so_far, spread
from .runs import history_array

MAZES = ("umaze", "tmaze", "fourrooms")
# Figure 3's seeds: the five the evaluation chapters train anyway (EVAL_BUDGET_SEEDS), so they cost the
# build nothing more; a rate over three seeds can never be decided (3 of 3 is [0.44, 1] at 95 %).
SEEDS = (0, 1, 2, 3, 4)
# The ablations: 3 seeds on the U-maze, 1 on the others (both priors), for the book's time on 2 cores.
# Not fewer on the U-maze: without boredom in the uniform prior its seeds differ (book budget: dynamics
# rank 0.999, 0.57, 0.79 for seeds 0, 1, 2), so one seed would decide Figure 10's verdict by chance.
ABLATION_SEEDS = {"umaze": (0, 1, 2), "tmaze": (0,), "fourrooms": (0,)}
PRIORS = ("nonuniform", "uniform")


# --- the runs -------------------------------------------------------------------------------
def progression_specs(budget: str | None = None, seeds=None) -> list[dict]:
    """The default ERL runs: every maze, ``seeds`` (default :data:`SEEDS`; maze-major order)."""
    return [spec("erl", m, seed=s, budget=budget) for m in MAZES for s in (SEEDS if seeds is None else seeds)]


def ablation_specs(budget: str | None = None, prior: str | None = None, seeds=None) -> list[dict]:
    """The beta' = 0 runs of Appendix A (one prior, or both when ``prior`` is None), with ``seeds`` on
    every maze (default :data:`ABLATION_SEEDS`, per maze)."""
    priors = PRIORS if prior is None else (prior,)
    return [spec("erl", m, prior=p, seed=s, budget=budget, boredom_weight=0.0)
            for p in priors for m in MAZES for s in (ABLATION_SEEDS[m] if seeds is None else seeds)]


def ablation_runs(prior: str, budget: str | None = None, seeds=None, ablation_seeds=None,
                  progress: bool = False) -> tuple[dict, dict]:
    """({maze: {seed: beta' = 0 run}}, {maze: {seed: default run}}) of one prior, from the run store
    (trained if missing); ``seeds`` and ``ablation_seeds`` as in :func:`progression_specs` and
    :func:`ablation_specs`."""
    from .experiments import get_runs

    specs_ab, specs_def = ablation_specs(budget, prior, ablation_seeds), progression_specs(budget, seeds)
    runs = get_runs(specs_ab + specs_def, progress=progress)
    return runs_by_maze(specs_ab, runs[:len(specs_ab)]), runs_by_maze(specs_def, runs[len(specs_ab):])


def ablation_summary(ablation: dict, default: dict) -> dict:
    """{maze: {"ablation" | "default": {seed: :func:`final_numbers`}}} of :func:`ablation_runs`' runs."""
    out = {}
    for maze in ablation:
        env = GridWorld.from_name(maze)
        out[maze] = {"ablation": {s: final_numbers(r, env) for s, r in ablation[maze].items()},
                     "default": {s: final_numbers(r, env) for s, r in default[maze].items()}}
    return out


def chapter_specs(budget: str | None = None) -> list[dict]:
    """Every run of the ablation chapter (default runs and both ablations), for one ``get_runs`` call."""
    return progression_specs(budget) + ablation_specs(budget)


def runs_by_maze(specs: list[dict], runs: list[dict]) -> dict:
    """{maze: {seed: result}} of ``runs``, the results of ``specs`` in the same order."""
    out = {}
    for s, r in zip(specs, runs):
        out.setdefault(s["env"], {})[s["seed"]] = r
    return out


# --- per-run numbers --------------------------------------------------------------------------
def snapshot_table(result: dict, env: GridWorld) -> dict:
    """Per snapshot: update, dynamics rank of the snapshot, reach so far (steps), embedding (list)."""
    x, reach = history_array(result, "reach")
    best = np.maximum.accumulate(reach)
    updates = np.asarray(result["snapshot_updates"]).tolist()
    at = [int(best[np.searchsorted(x, u, side="right") - 1]) if (x <= u).any() else 0 for u in updates]
    return dict(updates=updates,
                dynamics_rank=[dynamics_rank(e, env) for e in result["snapshots"]],
                reach=at, furthest=int(env.distances(env.start).max()),
                embeddings=np.round(np.asarray(result["snapshots"], float), 5).tolist())


def final_numbers(result: dict, env: GridWorld) -> dict:
    """Final dynamics rank, reach so far (fraction of the furthest distance), coverage, spread."""
    _, frac = reach_so_far(result, env)
    return dict(dynamics_rank=float(result["metrics"]["dynamics_rank"]), reach_fraction=float(frac[-1]),
                coverage=float(result["metrics"]["coverage"]), spread=spread(result["embedding"]))
