"""Figures 9 and 10 (Appendix A): the representation without the boredom term (beta' = 0).

:func:`fig9` (non-uniform prior: does exploration stop?) and :func:`fig10` (uniform
prior: is phi less dynamics-aware?) compare the beta' = 0 runs of
:func:`erl_lite.progression.ablation_specs` with the default runs, with the curves
of Figure 3 (:func:`.fig3.plot_curves`). :func:`describe_exploration` and
:func:`describe_rank` turn a figure's ``data["summary"]`` into the verdict
sentences the ablation chapter prints.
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


def three_way(ablation: float, default: float, margin: float, below: str, above: str, within: str) -> str:
    """``below`` if the ablation's value is more than ``margin`` under the default's, ``above`` if more
    than ``margin`` over it, else ``within``."""
    return below if ablation < default - margin else above if ablation > default + margin else within


def describe_exploration(summary: dict, maze: str, margin: float = 0.1, rank_margin: float = 0.05) -> str:
    """Two sentences, from the numbers, on Figure 9's two claims: did the ablation explore less than
    ERL, and is its final representation less complete (dynamics rank)?

    Compares the reach so far (fraction of the furthest BFS distance, mean over seeds) of the
    beta' = 0 runs with the default runs (a difference within ``margin`` counts as no effect),
    then their final dynamics ranks (within ``rank_margin``: the same).
    """
    ab, de = ablation_and_default(summary, maze, "reach_fraction")
    cov_ab, cov_de = ablation_and_default(summary, maze, "coverage")
    rk_ab, rk_de = ablation_and_default(summary, maze, "dynamics_rank")
    n = len(summary[maze]["ablation"])
    verdict = three_way(ab, de, margin, "exploration stopped short without boredom, as the paper reports",
                      "it got further without boredom, against the paper",
                      f"within {margin:.0%} of ERL: exploration did not stop short here")
    rank = three_way(rk_ab, rk_de, rank_margin, "less dynamics-aware without boredom, as the paper's "
                     "\"incomplete representations\"", "more dynamics-aware without boredom, against the paper",
                     f"the same within {rank_margin}")
    return (f"{style.MAZE_TITLES[maze]}: beta'=0 reached {ab:.0%} of the furthest distance "
            f"(mean of {n} seed{'s' if n > 1 else ''}; coverage {cov_ab:.0%}), ERL {de:.0%} "
            f"(coverage {cov_de:.0%}): {verdict}. Its final representation has dynamics rank "
            f"{rk_ab:.2f} against ERL's {rk_de:.2f}: {rank}.")


def claim_checks(summary: dict, figure: str, margin: float = 0.1, rank_margin: float = 0.05) -> dict:
    """{maze: [bool]} the paper's claims, per maze, as :func:`describe_exploration` and
    :func:`describe_rank` judge them: Figure 9, exploration stopped short and a less
    dynamics-aware representation; Figure 10, a less dynamics-aware representation."""
    out = {}
    for maze in summary:
        rk_ab, rk_de = ablation_and_default(summary, maze, "dynamics_rank")
        checks = [rk_ab < rk_de - rank_margin]  # three_way's "below"
        if figure == "fig9":
            ab, de = ablation_and_default(summary, maze, "reach_fraction")
            checks.insert(0, ab < de - margin)
        out[maze] = checks
    return out


def describe_rank(summary: dict, maze: str, margin: float = 0.05) -> str:
    """One sentence, from the numbers, on the ablation's dynamics rank against ERL's (Figure 10)."""
    ab, de = ablation_and_default(summary, maze, "dynamics_rank")
    n = len(summary[maze]["ablation"])
    verdict = three_way(ab, de, margin, "less dynamics-aware without boredom, as the paper reports",
                      "more dynamics-aware without boredom, against the paper",
                      f"the same within {margin}: no effect of the boredom term here")
    return (f"{style.MAZE_TITLES[maze]}: dynamics rank {ab:.2f} with beta'=0 "
            f"(mean of {n} seed{'s' if n > 1 else ''}) against {de:.2f} for ERL: {verdict}.")
