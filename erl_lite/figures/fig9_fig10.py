"""Figures 9 and 10 (Appendix A): the representation without the boredom term (beta' = 0).

:func:`fig9` (non-uniform prior: does exploration stop?) and :func:`fig10` (uniform
prior: is phi less dynamics-aware?) compare the beta' = 0 runs of
:func:`erl_lite.progression.ablation_specs` with the default runs, with the curves
of Figure 3 (:func:`.fig3.plot_curves`). :func:`describe_exploration` and
:func:`describe_rank` turn a figure's ``data["summary"]`` into the sentences the ablation chapter
prints, from the verdicts of :mod:`erl_lite.evaluate.fig9_fig10` (difference of means over seeds).
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..envs.gridworld import GridWorld
from ..progression import ABLATION_SEEDS, MAZES, ablation_runs, ablation_summary, snapshot_table
from . import register, style
from .fig3 import plot_curves


def _final_row(fig_axes, by_maze, seed=0, title=""):
    for ax, maze in zip(fig_axes, MAZES):
        env = GridWorld.from_name(maze)
        res = by_maze[maze][seed]
        style.plot_embedding(ax, res["embedding"], env, s=6, label="BFS dist. from $s_0$")
        ax.set_title(f"{style.MAZE_TITLES[maze]}{title}, seed {seed}\n"
                     f"rank {res['metrics']['dynamics_rank']:.2f}, update {int(res['snapshot_updates'][-1])}",
                     fontsize=9)


def _ablation_figure(prior: str, budget: str | None, name: str):
    ablation, default = ablation_runs(prior, budget)
    fig = plt.figure(figsize=(15, 8.5))
    gs = fig.add_gridspec(2, 6, height_ratios=[1, 0.9], hspace=0.45, wspace=1.2)
    prior_words = "non-uniform prior" if prior == "nonuniform" else "uniform prior"
    _final_row([fig.add_subplot(gs[0, 2 * i:2 * i + 2]) for i in range(3)], ablation,
               title=r" ($\beta'=0$)")
    ax_reach, ax_rank = fig.add_subplot(gs[1, :3]), fig.add_subplot(gs[1, 3:])
    plot_curves(ax_reach, ax_rank, default, "-", r" ERL")
    plot_curves(ax_reach, ax_rank, ablation, "--", r" $\beta'=0$")
    ax_reach.set_title("Exploration (solid: ERL, non-uniform; dashed: $\\beta'=0$, " + prior_words + ")",
                       fontsize=10)
    ax_rank.set_title("Dynamics rank (solid: ERL; dashed: $\\beta'=0$)", fontsize=10)
    ax_rank.legend(fontsize=7, loc="lower right", ncol=2)
    fig.suptitle(f"{name}: representations learned without the boredom term ($\\beta' = 0$), {prior_words}",
                 y=0.99)
    data = {"prior": prior, "seeds": {m: list(ABLATION_SEEDS[m]) for m in MAZES},
            "summary": ablation_summary(ablation, default),
            "ablation": {m: {s: snapshot_table(r, GridWorld.from_name(m)) for s, r in ablation[m].items()}
                         for m in MAZES}}
    return fig, data


@register("fig9", "Figure 9: beta' = 0 in the non-uniform prior (does exploration stop?)")
def fig9(budget: str | None = None):
    """Figure 9 (Appendix A.1): without boredom, non-uniform prior, against the default runs."""
    return _ablation_figure("nonuniform", budget, "Figure 9")


@register("fig10", "Figure 10: beta' = 0 in the uniform prior (dynamics-awareness)")
def fig10(budget: str | None = None):
    """Figure 10 (Appendix A.2): without boredom, uniform prior, against the default runs."""
    return _ablation_figure("uniform", budget, "Figure 10")


def mean_over_seeds(summary: dict, maze: str, which: str, key: str) -> float:
    """Mean of one final number over the seeds of ``summary[maze][which]``."""
    return float(np.mean([v[key] for v in summary[maze][which].values()]))


def ablation_and_default(summary: dict, maze: str, key: str) -> tuple[float, float]:
    """(beta' = 0, ERL) means over seeds of one final number of ``summary[maze]``."""
    return mean_over_seeds(summary, maze, "ablation", key), mean_over_seeds(summary, maze, "default", key)


def _reading(v, yes: str, no: str) -> str:
    """The words for a verdict's class: ``yes`` (reproduces), ``no`` (does not) or inconclusive at n seeds."""
    from ..evaluate import verdict as V

    if v.status == V.REPRODUCES:
        return yes
    if v.status == V.FAILS:
        return no
    why = ("one seed has no interval" if not np.isfinite(v.low) else
           f"about {v.seeds_needed} seeds would decide it" if v.seeds_needed else "the interval holds the margin")
    return f"inconclusive at {v.n} seed{'s' * (v.n > 1)} ({why})"


def _seeds(summary: dict, maze: str, which: str) -> str:
    n = len(summary[maze][which])
    return f"mean of {n} seed{'s' * (n > 1)}"


def describe_exploration(summary: dict, maze: str) -> str:
    """Two sentences, from the verdicts, on Figure 9's claims on one maze: does exploration stop short
    without boredom (the main check: ERL's reach so far above beta' = 0's by more than the margin,
    :func:`erl_lite.evaluate.fig9_fig10.maze_verdicts`), and is the representation less complete (the
    final dynamics rank, beside it)?"""
    from ..evaluate import fig9_fig10 as ab_check

    v = ab_check.maze_verdicts(summary, maze, "fig9")
    ab, de = ablation_and_default(summary, maze, "reach_fraction")
    cov_ab, cov_de = ablation_and_default(summary, maze, "coverage")
    rk_ab, rk_de = ablation_and_default(summary, maze, "dynamics_rank")
    reach = _reading(v["reach_fraction"], "exploration stops short without boredom, as the paper reports",
                     f"exploration does not stop short here (ERL is not ahead by more than "
                     f"{ab_check.REACH_MARGIN:.0%} of the furthest distance)")
    rank = _reading(v["dynamics_rank"], "less dynamics-aware without boredom, as the paper's "
                    "\"incomplete representations\"",
                    f"not less dynamics-aware by more than {ab_check.RANK_MARGIN}")
    return (f"{style.MAZE_TITLES[maze]}: beta'=0 reached {ab:.0%} of the furthest distance "
            f"({_seeds(summary, maze, 'ablation')}; coverage {cov_ab:.0%}), ERL {de:.0%} "
            f"({_seeds(summary, maze, 'default')}; coverage {cov_de:.0%}); ERL minus beta'=0 "
            f"{v['reach_fraction'].describe()}: {reach}. Final dynamics rank {rk_ab:.2f} against ERL's "
            f"{rk_de:.2f}, ERL minus beta'=0 {v['dynamics_rank'].describe()}: {rank}.")


def describe_rank(summary: dict, maze: str) -> str:
    """One sentence, from the verdict, on Figure 10's claim on one maze: ERL's final dynamics rank above
    beta' = 0's (uniform prior) by more than the margin (:func:`erl_lite.evaluate.fig9_fig10.maze_verdicts`)."""
    from ..evaluate import fig9_fig10 as ab_check

    v = ab_check.maze_verdicts(summary, maze, "fig10")["dynamics_rank"]
    ab, de = ablation_and_default(summary, maze, "dynamics_rank")
    words = _reading(v, "less dynamics-aware without boredom, as the paper reports",
                     f"not less dynamics-aware by more than {ab_check.RANK_MARGIN}: no effect of the boredom "
                     "term shown here")
    return (f"{style.MAZE_TITLES[maze]}: dynamics rank {ab:.2f} with beta'=0 ({_seeds(summary, maze, 'ablation')}) "
            f"against {de:.2f} for ERL ({_seeds(summary, maze, 'default')}); ERL minus beta'=0 {v.describe()}: "
            f"{words}.")
