"""Figures 4 and 5: learning curves of an actor-critic on each frozen representation, three mazes.

* ``fig4``: linear function approximation (:mod:`erl_lite.evaluate.lfa`), with
  the exact companion the paper lacks: the R^2 of the least-squares fit of V*
  on each representation (bottom row);
* ``fig5``: control with a deep actor-critic on phi (:mod:`erl_lite.evaluate.control`).

Both read their curves from the run store (:func:`erl_lite.evaluate.protocol.get_curves`),
so the chapter and ``python -m erl_lite figure fig4`` share them.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..evaluate.protocol import ENVS, LABELS, REPRESENTATIONS, compare, final_returns, get_curves
from ..envs.gridworld import GridWorld
from ..evaluate.task import goal_state, optimal_return
from . import register, style


def curve_data(curves: dict) -> dict:
    """The JSON of a figure: per maze and representation, x, per-seed curves, R^2 and final returns."""
    data: dict = {}
    for (env_name, rep), runs in curves.items():
        env = GridWorld.load(env_name)
        cfg = runs[0]["config"]
        goal = goal_state(env, cfg.goal)
        maze = data.setdefault(env_name, {"goal": int(goal), "goal_cell": env.cells[goal].tolist(),
                                          "optimal_return": optimal_return(env, goal, cfg.start, cfg.gamma),
                                          "representations": {}})
        maze["representations"][rep] = {
            "label": LABELS[rep],
            "seeds": [int(c["config"].seed) for c in runs],
            "representation_ids": [c["config"].representation for c in runs],
            "episodes": runs[0]["episodes"].tolist(),
            "return": [c["return"].tolist() for c in runs],
            "success": [c["success"].tolist() for c in runs],
            "final_return": final_returns(runs).tolist(),
            "r2": [float(c["r2"]) for c in runs],
        }
    for env_name in data:
        data[env_name]["comparisons"] = [compare(curves, env_name, "erl", b)
                                         for b in ("laprep", "laprep-d3", "laprep-uniform", "allo")
                                         if (env_name, b) in curves and (env_name, "erl") in curves]
    return data


def plot_curves(axes, curves: dict, envs=ENVS, key: str = "return", ylabel: str = "episode return"):
    """One panel per maze: mean over seeds with 95% bands per representation, V* ceiling dotted."""
    for ax, env_name in zip(axes, envs):
        for rep in REPRESENTATIONS:
            if (env_name, rep) not in curves:
                continue
            runs = curves[env_name, rep]
            style.plot_band(ax, runs[0]["episodes"], np.stack([c[key] for c in runs]),
                            style.COLORS[rep], LABELS[rep], style.LINESTYLES.get(rep, "-"), seeds="ends",
                            ends=final_returns(runs, key))
        env = GridWorld.load(env_name)
        cfg = next(runs[0]["config"] for (e, _), runs in curves.items() if e == env_name)
        if key == "return":
            ax.axhline(optimal_return(env, goal_state(env, cfg.goal), cfg.start, cfg.gamma),
                       color="k", ls=":", lw=1, label=r"$E[V^*(s_0)]$")
        ax.set_title(style.MAZE_TITLES.get(env_name, env_name))
        ax.set_xlabel("training episodes")
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=8)


def plot_r2(axes, curves: dict, envs=ENVS):
    """One panel per maze: R^2 of the least-squares fit of V* on each representation (bar: mean, dots: seeds)."""
    for ax, env_name in zip(axes, envs):
        reps = [r for r in REPRESENTATIONS if (env_name, r) in curves]
        for i, rep in enumerate(reps):
            r2 = np.array([c["r2"] for c in curves[env_name, rep]])
            ax.bar(i, r2.mean(), color=style.COLORS[rep], alpha=0.7)
            ax.plot(np.full(len(r2), i), r2, "k.", ms=4)
        ax.set_xticks(range(len(reps)))
        ax.set_xticklabels([LABELS[r] for r in reps], rotation=20, ha="right", fontsize=8)
        ax.set_ylim(0, 1)
    axes[0].set_ylabel(r"$R^2$ of $V^*$ on $[\phi, 1]$")


@register("fig4", "Figure 4: linear function approximation on each representation, three mazes (+ R^2 of V*)")
def fig4(budget: str):
    """Figure 4: learning curves of the linear critic (top), R^2 of V* on each representation (bottom)."""
    curves = get_curves("lfa", budget=budget)
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), gridspec_kw=dict(height_ratios=[3, 2]))
    plot_curves(axes[0], curves)
    plot_r2(axes[1], curves)
    fig.suptitle(f"Linear critic on phi, one-hot actor: mean and 95% band over seeds ({budget} budget)")
    fig.tight_layout()
    return fig, curve_data(curves)


@register("fig5", "Figure 5: control, a deep actor-critic on each representation, three mazes")
def fig5(budget: str):
    """Figure 5: learning curves of the deep actor-critic on each representation."""
    curves = get_curves("control", budget=budget)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    plot_curves(axes, curves, ylabel="episode return")
    fig.suptitle(f"Actor-critic MLP on phi: mean and 95% band over seeds ({budget} budget)")
    fig.tight_layout()
    return fig, curve_data(curves)
