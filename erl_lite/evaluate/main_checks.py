"""The main check of every gridworld claim of the paper, in one place, for any set of seeds.

Each claim's verdict is its main check, a class computed from one statistic per seed with its interval
(:mod:`erl_lite.evaluate.verdict`); the chapters report other checks beside it. Per figure, a function
takes the numbers its chapter computes and returns ``(class, {check: Verdict})``:

* :func:`sec3`: per maze and method (eq. (4) on random walks, Lap-rep), the dynamics rank of the uniform
  prior's runs minus the non-uniform prior's, above :data:`DAMAGE_MARGIN` (the non-uniform prior damages);
* :func:`fig3`: per maze, the rate of seeds whose final dynamics rank orders the maze (:mod:`.fig3`);
* :func:`fig4_fig5`: per maze, ours minus Lap-rep (d = 2, non-uniform prior) on the final return of
  the linear critic (Figure 4) or the actor-critic (Figure 5), above 0 (:func:`.protocol.final_returns`);
* :func:`fig7`: per maze, ours dense and ours mix each minus the sparse reward on the final success rate
  (the paper's "effective in reward shaping": better than the task's own reward); the comparisons with
  L2 (deceptive only where a wall stands between s0 and g) and Lap-rep are reported beside it;
* :func:`fig8`: per maze, ours' mean final success above 0.5 and DCO's below it (:func:`.hierarchy.verdicts`);
* :func:`fig9_fig10`: per maze, ERL minus beta' = 0 on the reach so far (Figure 9) or the final dynamics
  rank (Figure 10) (:mod:`.fig9_fig10`);
* :func:`appendix_c`: the rate of U-maze seeds whose skills step like a random walk early and get less
  random (:func:`erl_lite.metrics.switching_utility`).

A claim needs every check (:func:`erl_lite.evaluate.verdict.all_of`). :func:`compute` trains (or reads
from the run store) what a figure needs for any seeds, so the stability study
(``benchmarks/verdict_stability.py verdicts``) runs the chapters' checks on seeds 5-9 or under other
CPU kernels.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from . import verdict as V

FIGURES = ("sec3", "fig3", "fig4", "fig5", "fig7", "fig8", "fig9", "fig10", "appendix_c")
MAIN_CHECKS = {
    "sec3": "Sec. 3: dynamics rank, uniform minus non-uniform prior, margin 0.05, eq. (4) and Lap-rep, every maze",
    "fig3": "Figure 3: seeds whose final dynamics rank is at least 0.9, every maze",
    "fig4": "Figure 4: ours minus Lap-rep (d = 2), final return of the linear critic, every maze",
    "fig5": "Figure 5: ours minus Lap-rep (d = 2), final return of the actor-critic, every maze",
    "fig7": "Figure 7 (gridworlds): ours dense and mix minus sparse, final success rate, every maze",
    "fig8": "Figure 8 (gridworlds): ours' final success above 0.5 and DCO's below, every maze",
    "fig9": "Figure 9: ERL minus beta' = 0 (non-uniform prior), reach so far, margin 0.1, every maze",
    "fig10": "Figure 10: ERL minus beta' = 0 (uniform prior), final dynamics rank, margin 0.05, every maze",
    "appendix_c": "Appendix C: U-maze seeds whose skills step like a random walk early and sharpen",
}
"""Each figure's main check, in words"""
FIG7_MAIN = (("erl-dense", "sparse"), ("erl-mix", "sparse"))
"""Figure 7's main comparisons (ours, other): each shaped reward of ours against the sparse task reward"""


DAMAGE_MARGIN = 0.05
"""dynamics rank lost to the non-uniform prior that counts as damage (Sec. 3)"""
SEC3_METHODS = {"eq. (4)": dict(method="erl", p_rw=1.0, boredom_weight=0.0), "Lap-rep": dict(method="laprep")}
"""Sec. 3's representations learned from random walks: spec arguments (chapter 2's runs)"""


def sec3(ranks: Mapping[tuple, Sequence[float]]) -> tuple[str, dict]:
    """{(method, maze, prior): [per-seed final dynamics ranks]} -> (class, {"maze: method": Verdict of the
    uniform prior's mean rank minus the non-uniform prior's, against :data:`DAMAGE_MARGIN`})."""
    per = {}
    for method, maze in dict.fromkeys((k[0], k[1]) for k in ranks):
        per[f"{maze}: {method}"] = V.difference_verdict(ranks[method, maze, "uniform"],
                                                        ranks[method, maze, "nonuniform"], DAMAGE_MARGIN)
    return V.all_of(list(per.values())), per


def fig3(per_maze: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> tuple[str, dict]:
    """{maze: ([n] final ranks, [n] reach fractions)} -> (class, {maze: rate of seeds that order it})."""
    from . import fig3 as f3

    status, per = f3.verdict(per_maze)
    return status, {m: v["orders"] for m, v in per.items()}


def fig4_fig5(curves: dict, other: str = "laprep", fraction: float = 0.1) -> tuple[str, dict]:
    """``curves`` of :func:`erl_lite.evaluate.protocol.get_curves` -> (class, {maze: Verdict of ours minus
    ``other`` on each seed's mean return over its last ``fraction`` of batches})."""
    from .protocol import final_returns

    mazes = list(dict.fromkeys(e for e, _ in curves))
    per = {m: V.difference_verdict(final_returns(curves[m, "erl"], fraction=fraction),
                                   final_returns(curves[m, other], fraction=fraction)) for m in mazes}
    return V.all_of(list(per.values())), per


def fig7(results: dict, fraction: float = 0.1, pairs=FIG7_MAIN) -> tuple[str, dict]:
    """Reward-shaping ``results`` ({maze: :func:`erl_lite.evaluate.shaping.get_shaping`'s dict}) ->
    (class, {"maze: ours vs other": Verdict of the difference of final success rates})."""
    from .shaping import final_values

    per = {}
    for m, res in results.items():
        for a, b in pairs:
            means = [[float(y.mean()) for y in final_values(res, v, "success", fraction)] for v in (a, b)]
            per[f"{m}: {a} vs {b}"] = V.difference_verdict(*means)
    return V.all_of(list(per.values())), per


def fig8(results: dict, fraction: float = 0.1) -> tuple[str, dict]:
    """Figure 8's ``results`` ({maze: :func:`erl_lite.evaluate.hierarchy.get_hierarchy`'s dict, or
    :mod:`.hierarchy_mujoco`'s, the same layout}) -> (class, {"maze: ours above 0.5": Verdict of ours'
    mean final success minus 0.5, "maze: DCO below 0.5": Verdict of 0.5 minus DCO's}): the claim needs
    both in every maze, so each check reads as the claim's. A maze where DCO was not run cannot
    reproduce the claim (at best inconclusive) and has no DCO check."""
    from .hierarchy import agent_rows, final_values

    per, classes = {}, []
    for m, res in results.items():
        per[f"{m}: ours above 0.5"] = V.mean_verdict(final_values(res, "ours", "success", fraction) - 0.5)
        if agent_rows(res, "dco"):
            per[f"{m}: DCO below 0.5"] = V.mean_verdict(0.5 - final_values(res, "dco", "success", fraction))
        else:
            classes.append(V.INCONCLUSIVE)
    return V.all_of(classes + list(per.values())), per


def fig9_fig10(summary: dict, figure: str) -> tuple[str, dict]:
    """A figure's ``data["summary"]`` (:func:`erl_lite.figures.fig9_fig10.fig9`) -> (class, {maze: Verdict
    of the main number, ERL minus beta' = 0})."""
    from . import fig9_fig10 as ab

    status, per = ab.verdict(summary, figure)
    main = ab.CHECKS[figure][0]
    return status, {m: checks[main] for m, checks in per.items()}


def appendix_c_seed(utility: dict) -> bool:
    """One seed of Appendix C: its ratio (eq. (5) per skill step over a random-walk step) is nearer 1 at
    the first snapshot than at the last, and its skills' entropy falls."""
    ratio, entropy = utility["ratio"], utility["entropy_low"]
    return bool(abs(ratio[0] - 1) < abs(ratio[-1] - 1) and entropy[-1] < entropy[0])


def appendix_c(utilities: Mapping[int, dict]) -> tuple[str, dict]:
    """{seed: :func:`erl_lite.metrics.switching_utility`} -> (class, {"umaze": rate of seeds})."""
    v = V.rate_verdict([appendix_c_seed(u) for u in utilities.values()])
    return v.status, {"umaze": v}


# --- the checks for any seeds, from the run store --------------------------------------------------
def compute(figure: str, seeds: Sequence[int], budget: str | None = None, progress: bool = False) -> dict:
    """``figure``'s main check on ``seeds`` (every run trained with those seeds, or read from the run
    store): {"status", "checks": {check: Verdict.to_dict()}, "per_seed": {check: [per-seed numbers]}}."""
    from .. import config as C

    if figure not in FIGURES:
        raise ValueError(f"unknown figure {figure!r}; one of {', '.join(FIGURES)}")
    seeds = tuple(int(s) for s in seeds)
    budget = C.get_budget(budget)
    status, checks, per_seed = _COMPUTE[figure](seeds, budget, progress)
    return dict(status=status, checks={k: v.to_dict() for k, v in checks.items()}, per_seed=per_seed)


def _erl_runs(seeds, budget, progress):
    from ..experiments import get_runs
    from ..progression import MAZES, progression_specs, runs_by_maze

    specs = progression_specs(budget, seeds=seeds)
    return runs_by_maze(specs, get_runs(specs, progress=progress)), MAZES


def _sec3(seeds, budget, progress):
    from ..envs.gridworld import GridWorld
    from ..experiments import get_runs, spec
    from ..metrics import dynamics_rank
    from ..progression import MAZES

    keys = [(name, m, p, s) for name in SEC3_METHODS for m in MAZES for p in ("uniform", "nonuniform")
            for s in seeds]
    specs = [spec(SEC3_METHODS[n]["method"], m, prior=p, seed=s, budget=budget,
                  **{k: v for k, v in SEC3_METHODS[n].items() if k != "method"}) for n, m, p, s in keys]
    runs = get_runs(specs, progress=progress)
    ranks = {}
    for (n, m, p, _), r in zip(keys, runs):
        ranks.setdefault((n, m, p), []).append(float(dynamics_rank(r["embedding"], GridWorld.from_name(m))))
    status, checks = sec3(ranks)
    return status, checks, {f"{m}: {n}, {p}": v for (n, m, p), v in ranks.items()}


def _fig3(seeds, budget, progress):
    from ..envs.gridworld import GridWorld
    from ..progression import final_numbers

    runs, mazes = _erl_runs(seeds, budget, progress)
    numbers = {m: [final_numbers(runs[m][s], GridWorld.from_name(m)) for s in seeds] for m in mazes}
    status, checks = fig3({m: ([x["dynamics_rank"] for x in v], [x["reach_fraction"] for x in v])
                           for m, v in numbers.items()})
    return status, checks, {m: [x["dynamics_rank"] for x in v] for m, v in numbers.items()}


def _fig4_fig5(agent):
    def run(seeds, budget, progress):
        from .protocol import final_returns, get_curves

        curves = get_curves(agent, representations=("erl", "laprep"), seeds=seeds, budget=budget,
                            progress=progress)
        status, checks = fig4_fig5(curves)
        per_seed = {f"{e}: {r}": final_returns(c).tolist() for (e, r), c in curves.items()}
        return status, checks, per_seed
    return run


def _fig7(seeds, budget, progress):
    from .shaping import get_shaping

    results = get_shaping(budget=budget, seeds=seeds, progress=progress)
    status, checks = fig7(results)
    per_seed = {f"{m}: {v}": [float(y.mean()) for y in _final(res, v)] for m, res in results.items()
                for v in sorted({x for pair in FIG7_MAIN for x in pair})}
    return status, checks, per_seed


def _final(result, variant):
    from .shaping import final_values

    return final_values(result, variant, "success", 0.1)


def _fig8(seeds, budget, progress):
    from .hierarchy import final_values, get_hierarchy

    results = get_hierarchy(budget=budget, seeds=seeds, progress=progress)
    status, checks = fig8(results)
    per_seed = {f"{m}: {v}": final_values(res, v, "success").tolist() for m, res in results.items()
                for v in ("ours", "dco")}
    return status, checks, per_seed


def _fig9_fig10(figure):
    def run(seeds, budget, progress):
        from ..progression import ablation_runs, ablation_summary

        summary = ablation_summary(*ablation_runs("nonuniform" if figure == "fig9" else "uniform", budget,
                                                  seeds, seeds, progress=progress))
        status, checks = fig9_fig10(summary, figure)
        from . import fig9_fig10 as ab

        main = ab.CHECKS[figure][0]
        per_seed = {f"{m}: {w}": [summary[m][w][s][main] for s in sorted(summary[m][w])]
                    for m in summary for w in ("default", "ablation")}
        return status, checks, per_seed
    return run


def _appendix_c(seeds, budget, progress):
    from .. import config as C
    from ..envs.gridworld import GridWorld
    from ..experiments import get_runs, spec
    from ..metrics import switching_utility

    env = GridWorld.from_name("umaze")
    c = C.erl_preset("umaze", budget).skill_length
    runs = get_runs([spec("erl", "umaze", seed=s, budget=budget) for s in seeds], progress=progress)
    utilities = {s: switching_utility(r, env, c) for s, r in zip(seeds, runs)}
    status, checks = appendix_c(utilities)
    return status, checks, {"umaze": [float(u["ratio"][-1]) for u in utilities.values()]}


_COMPUTE = {"sec3": _sec3, "fig3": _fig3, "fig4": _fig4_fig5("lfa"), "fig5": _fig4_fig5("control"), "fig7": _fig7,
            "fig8": _fig8, "fig9": _fig9_fig10("fig9"), "fig10": _fig9_fig10("fig10"),
            "appendix_c": _appendix_c}
