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
(``benchmarks/verdict_stability.py --verdicts``) runs the chapters' checks on seeds 5-9 or under other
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


def from_per_seed(figure: str, per_seed: Mapping[str, Sequence], other: str = "laprep",
                  pairs=FIG7_MAIN) -> tuple[str, dict]:
    """``figure``'s main check from its per-seed numbers, {"maze: what": [one number per seed]}:

    * ``sec3``: "maze: method, prior" -> final dynamics ranks;
    * ``fig3``: "maze" -> final dynamics ranks;
    * ``fig4``, ``fig5``: "maze: representation" -> final returns (ours is ``erl``, against ``other``);
    * ``fig7``: "maze: variant" -> final success rates (``pairs`` of variants);
    * ``fig8``: "maze: ours" | "maze: dco" -> final success rates;
    * ``fig9``, ``fig10``: "maze: default" | "maze: ablation" -> the main number (:mod:`.fig9_fig10`);
    * ``appendix_c``: "umaze" -> whether each seed shows Appendix C's picture (:func:`appendix_c_seed`).

    Returns (class, {check: Verdict}). Every chapter's check and :func:`compute` go through here, so the
    seeds of several study files pool by joining their lists (:func:`pooled`)."""
    from . import fig3 as f3
    from . import fig9_fig10 as ab

    if figure not in FIGURES:
        raise ValueError(f"unknown figure {figure!r}; one of {', '.join(FIGURES)}")
    mazes = list(dict.fromkeys(k.split(": ")[0] for k in per_seed))
    x = {k: np.asarray(v, dtype=float) for k, v in per_seed.items()}
    per, classes = {}, []
    if figure == "sec3":
        for k in per_seed:
            maze, (method, _) = k.split(": ")[0], k.split(": ", 1)[1].rsplit(", ", 1)
            per[f"{maze}: {method}"] = V.difference_verdict(x[f"{maze}: {method}, uniform"],
                                                            x[f"{maze}: {method}, nonuniform"], DAMAGE_MARGIN)
    elif figure == "fig3":
        per = {m: V.rate_verdict([f3.seed_orders_maze(r) for r in x[m]]) for m in mazes}
    elif figure in ("fig4", "fig5"):
        per = {m: V.difference_verdict(x[f"{m}: erl"], x[f"{m}: {other}"]) for m in mazes}
    elif figure == "fig7":
        per = {f"{m}: {a} vs {b}": V.difference_verdict(x[f"{m}: {a}"], x[f"{m}: {b}"]) for m in mazes
               for a, b in pairs}
    elif figure == "fig8":
        for m in mazes:
            per[f"{m}: ours above 0.5"] = V.mean_verdict(x[f"{m}: ours"] - 0.5)
            if f"{m}: dco" in x and x[f"{m}: dco"].size:
                per[f"{m}: DCO below 0.5"] = V.mean_verdict(0.5 - x[f"{m}: dco"])
            else:  # DCO not run: the claim cannot reproduce here
                classes.append(V.INCONCLUSIVE)
    elif figure in ("fig9", "fig10"):
        margin = ab.MARGINS[ab.CHECKS[figure][0]]
        per = {m: V.difference_verdict(x[f"{m}: default"], x[f"{m}: ablation"], margin) for m in mazes}
    else:  # appendix_c
        per = {m: V.rate_verdict(per_seed[m]) for m in mazes}
    return V.all_of(classes + list(per.values())), per


def sec3(ranks: Mapping[tuple, Sequence[float]]) -> tuple[str, dict]:
    """{(method, maze, prior): [per-seed final dynamics ranks]} -> (class, {"maze: method": Verdict of the
    uniform prior's mean rank minus the non-uniform prior's, against :data:`DAMAGE_MARGIN`})."""
    return from_per_seed("sec3", {f"{maze}: {method}, {prior}": v for (method, maze, prior), v in ranks.items()})


def fig3(per_maze: Mapping[str, Sequence[float]]) -> tuple[str, dict]:
    """{maze: [n] final dynamics ranks} -> (class, {maze: the rate of seeds that order it})."""
    return from_per_seed("fig3", per_maze)


def per_seed_fig4_fig5(curves: dict, fraction: float = 0.1) -> dict:
    """``curves`` of :func:`erl_lite.evaluate.protocol.get_curves` -> {"maze: representation": each seed's
    mean return over its last ``fraction`` of batches}."""
    from .protocol import final_returns

    return {f"{e}: {r}": final_returns(c, fraction=fraction).tolist() for (e, r), c in curves.items()}


def fig4_fig5(curves: dict, other: str = "laprep", fraction: float = 0.1) -> tuple[str, dict]:
    """``curves`` of :func:`erl_lite.evaluate.protocol.get_curves` -> (class, {maze: Verdict of ours minus
    ``other`` on each seed's mean return over its last ``fraction`` of batches})."""
    return from_per_seed("fig4", per_seed_fig4_fig5(curves, fraction), other=other)


def per_seed_fig7(results: dict, variants, fraction: float = 0.1) -> dict:
    """Reward-shaping ``results`` ({maze: :func:`erl_lite.evaluate.shaping.get_shaping`'s dict, or the SAC
    runs' of :mod:`.shaping_sac`}) -> {"maze: variant": each seed's final success rate}."""
    from .shaping import final_values

    return {f"{m}: {v}": [float(y.mean()) for y in final_values(res, v, "success", fraction)]
            for m, res in results.items() for v in variants}


def fig7(results: dict, fraction: float = 0.1, pairs=FIG7_MAIN) -> tuple[str, dict]:
    """Reward-shaping ``results`` -> (class, {"maze: ours vs other": Verdict of the difference of final
    success rates}), ``pairs`` of (ours, other) variants."""
    variants = list(dict.fromkeys(v for pair in pairs for v in pair))
    return from_per_seed("fig7", per_seed_fig7(results, variants, fraction), pairs=pairs)


def per_seed_fig8(results: dict, fraction: float = 0.1) -> dict:
    """Figure 8's ``results`` ({maze: :func:`erl_lite.evaluate.hierarchy.get_hierarchy`'s dict, or
    :mod:`.hierarchy_mujoco`'s, the same layout}) -> {"maze: ours" | "maze: dco": final success rates}
    (no ``dco`` entry where DCO was not run)."""
    from .hierarchy import agent_rows, final_values

    return {f"{m}: {v}": final_values(res, v, "success", fraction).tolist() for m, res in results.items()
            for v in ("ours", "dco") if agent_rows(res, v)}


def fig8(results: dict, fraction: float = 0.1) -> tuple[str, dict]:
    """Figure 8's ``results`` -> (class, {"maze: ours above 0.5": Verdict of ours' mean final success minus
    0.5, "maze: DCO below 0.5": Verdict of 0.5 minus DCO's}): the claim needs both in every maze, so each
    check reads as the claim's. A maze where DCO was not run cannot reproduce the claim (at best
    inconclusive) and has no DCO check."""
    return from_per_seed("fig8", per_seed_fig8(results, fraction))


def per_seed_fig9_fig10(summary: dict, figure: str) -> dict:
    """A figure's ``data["summary"]`` (:func:`erl_lite.progression.ablation_summary`) -> {"maze: default" |
    "maze: ablation": each seed's main number (reach so far for Figure 9, final rank for Figure 10)}."""
    from . import fig9_fig10 as ab

    main = ab.CHECKS[figure][0]
    return {f"{m}: {w}": [summary[m][w][s][main] for s in sorted(summary[m][w])]
            for m in summary for w in ("default", "ablation")}


def fig9_fig10(summary: dict, figure: str) -> tuple[str, dict]:
    """A figure's ``data["summary"]`` -> (class, {maze: Verdict of the main number, ERL minus beta' = 0})."""
    return from_per_seed(figure, per_seed_fig9_fig10(summary, figure))


def appendix_c_seed(utility: dict) -> bool:
    """One seed of Appendix C: its ratio (eq. (5) per skill step over a random-walk step) is nearer 1 at
    the first snapshot than at the last, and its skills' entropy falls."""
    ratio, entropy = utility["ratio"], utility["entropy_low"]
    return bool(abs(ratio[0] - 1) < abs(ratio[-1] - 1) and entropy[-1] < entropy[0])


def appendix_c(utilities: Mapping[int, dict]) -> tuple[str, dict]:
    """{seed: :func:`erl_lite.metrics.switching_utility`} -> (class, {"umaze": rate of seeds})."""
    return from_per_seed("appendix_c", {"umaze": [appendix_c_seed(u) for u in utilities.values()]})


def pooled(files: Sequence[dict], figure: str) -> tuple[str, dict, int] | None:
    """``figure``'s main check on the seeds of several study files together (each file's ``per_seed``
    lists joined; seeds 0-4 and 5-9, or one set of seeds under two kernels, each run counting once):
    (class, {check: Verdict}, number of files), or None if no file holds ``figure``."""
    held = [f["figures"][figure]["per_seed"] for f in files if figure in f["figures"]]
    if not held:
        return None
    joined = {k: [x for h in held for x in h.get(k, [])] for k in dict.fromkeys(k for h in held for k in h)}
    status, checks = from_per_seed(figure, joined)
    return status, checks, len(held)


# --- the checks for any seeds, from the run store --------------------------------------------------
def compute(figure: str, seeds: Sequence[int], budget: str | None = None, progress: bool = False) -> dict:
    """``figure``'s main check on ``seeds`` (every run trained with those seeds, or read from the run
    store): {"status", "checks": {check: Verdict.to_dict()}, "per_seed": :func:`from_per_seed`'s input}."""
    from .. import config as C

    if figure not in FIGURES:
        raise ValueError(f"unknown figure {figure!r}; one of {', '.join(FIGURES)}")
    seeds = tuple(int(s) for s in seeds)
    budget = C.get_budget(budget)
    per_seed = _COMPUTE[figure](seeds, budget, progress)
    status, checks = from_per_seed(figure, per_seed)
    return dict(status=status, checks={k: v.to_dict() for k, v in checks.items()}, per_seed=per_seed)


def _sec3(seeds, budget, progress):
    from ..envs.gridworld import GridWorld
    from ..experiments import get_runs, spec
    from ..metrics import dynamics_rank
    from ..progression import MAZES

    keys = [(name, m, p, s) for name in SEC3_METHODS for m in MAZES for p in ("uniform", "nonuniform")
            for s in seeds]
    specs = [spec(SEC3_METHODS[n]["method"], m, prior=p, seed=s, budget=budget,
                  **{k: v for k, v in SEC3_METHODS[n].items() if k != "method"}) for n, m, p, s in keys]
    per_seed = {}
    for (n, m, p, _), r in zip(keys, get_runs(specs, progress=progress)):
        per_seed.setdefault(f"{m}: {n}, {p}", []).append(float(dynamics_rank(r["embedding"],
                                                                             GridWorld.from_name(m))))
    return per_seed


def _fig3(seeds, budget, progress):
    from ..experiments import get_runs
    from ..progression import progression_specs

    specs = progression_specs(budget, seeds=seeds)
    per_seed = {}
    for sp, r in zip(specs, get_runs(specs, progress=progress)):
        per_seed.setdefault(sp["env"], []).append(float(r["metrics"]["dynamics_rank"]))
    return per_seed


def _fig4_fig5(agent):
    def run(seeds, budget, progress):
        from .protocol import get_curves

        return per_seed_fig4_fig5(get_curves(agent, representations=("erl", "laprep"), seeds=seeds,
                                             budget=budget, progress=progress))
    return run


def _fig7(seeds, budget, progress):
    from .shaping import get_shaping

    variants = list(dict.fromkeys(v for pair in FIG7_MAIN for v in pair))
    return per_seed_fig7(get_shaping(budget=budget, seeds=seeds, progress=progress), variants)


def _fig8(seeds, budget, progress):
    from .hierarchy import get_hierarchy

    return per_seed_fig8(get_hierarchy(budget=budget, seeds=seeds, progress=progress))


def _fig9_fig10(figure):
    def run(seeds, budget, progress):
        from ..progression import ablation_runs, ablation_summary

        runs = ablation_runs("nonuniform" if figure == "fig9" else "uniform", budget, seeds, seeds,
                             progress=progress)
        return per_seed_fig9_fig10(ablation_summary(*runs), figure)
    return run


def _appendix_c(seeds, budget, progress):
    from .. import config as C
    from ..envs.gridworld import GridWorld
    from ..experiments import get_runs, spec
    from ..metrics import switching_utility

    env = GridWorld.from_name("umaze")
    c = C.erl_preset("umaze", budget).skill_length
    runs = get_runs([spec("erl", "umaze", seed=s, budget=budget) for s in seeds], progress=progress)
    return {"umaze": [appendix_c_seed(switching_utility(r, env, c)) for r in runs]}


_COMPUTE = {"sec3": _sec3, "fig3": _fig3, "fig4": _fig4_fig5("lfa"), "fig5": _fig4_fig5("control"), "fig7": _fig7,
            "fig8": _fig8, "fig9": _fig9_fig10("fig9"), "fig10": _fig9_fig10("fig10"),
            "appendix_c": _appendix_c}
