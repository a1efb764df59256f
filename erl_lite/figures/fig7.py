"""Figure 7: reward shaping with each frozen representation, three gridworlds, the PointMaze and the AntMaze.

Success rate (top row) and the goal task's discounted return (bottom row) of an
agent trained from s0 with each reward of :mod:`erl_lite.envs.rewards`, against
environment steps: mean over seeds with 95% bands, each seed's curve
exponentially smoothed (0.9) first, as in the paper. The gridworlds' agent is an
actor-critic (:mod:`erl_lite.evaluate.shaping`, per batch of 80 episodes), the
PointMaze's and the AntMaze's is stable-baselines3's SAC
(:mod:`erl_lite.evaluate.shaping_sac`, per episode; the AntMaze's at a small
fraction of the paper's length, as its chapter says).

The JSON holds every curve per seed, unsmoothed (steps and values per batch or
episode), the smoothed means on the common step grid, each seed's final success
rate, and the verdicts of :func:`erl_lite.evaluate.shaping.verdicts`; for the
continuous mazes also the reward-scale search and the scale each variant trained with.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..envs.gridworld import GridWorld
from ..evaluate import shaping, shaping_sac
from ..evaluate.protocol import ENVS
from . import register, style

# colour by where phi comes from, line style by reward kind (dense solid, mix dashed)
SOURCE_COLORS = {"erl": style.COLORS["erl"], "laprep": style.COLORS["laprep"],
                 "laprep-uniform": style.COLORS["laprep-uniform"], "allo": style.COLORS["allo"],
                 "position": "#8c564b", None: "black",
                 "bfs": "#bcbd22"}
KIND_LINESTYLES = {"dense": "-", "mix": "--", "sparse": ":"}
FINAL_FRACTION = 0.1
"""the dots at each curve's end: every seed's mean over its last 10% of episodes, the tables' final value"""
PANELS = (("success", "success rate\n(fraction of episodes reaching $g$)"),
          ("goal_return", "goal-task return $\\gamma^{t-1}$\n(0 if $g$ is not reached)"))


def variant_style(variant: str) -> tuple[str, str]:
    """(colour, line style) of a variant."""
    source, kind = shaping.VARIANTS[variant]
    return SOURCE_COLORS[source], KIND_LINESTYLES[kind]


def plot_shaping(axes, results: dict, key: str = "success", ylabel: str = "success rate",
                 num_points: int = 100, smooth: float = 0.9, titles: bool = True):
    """One panel per maze: every variant's mean over seeds with its 95% band, on the step grid."""
    for ax, env_name in zip(axes, results):
        res = results[env_name]
        for v in res["variants"]:
            x, ys = shaping.on_step_grid(res, v, key, num_points, smooth)
            color, ls = variant_style(v)
            final = [y.mean() for y in shaping.final_values(res, v, key, FINAL_FRACTION)]
            style.plot_band(ax, x, ys, color, shaping.LABELS[v], ls, seeds="ends", ends=final)
        cfg = res["config"]
        env = GridWorld.load(env_name)
        dist = int(env.distances(env.start)[int(res["goal"])])
        ceiling = 1.0 if key == "success" else cfg.gamma ** (dist - 1)
        ax.axhline(ceiling, color="k", lw=0.8, ls=(0, (1, 3)))
        if titles:
            ax.set_title(f"{style.MAZE_TITLES.get(env_name, env_name)}: goal {dist} steps from $s_0$, "
                         f"episodes of {cfg.episode_length}", fontsize=10)
        ax.set_xlabel("environment steps per agent")
        ax.set_ylim(-0.03, 1.03 * ceiling + 0.02)
    axes[0].set_ylabel(ylabel)


def variant_entry(res: dict, v: str, keys, fraction: float = 0.1, **fields) -> dict:
    """One variant's JSON: ``fields``, every seed's unsmoothed ``keys`` curves, the smoothed mean success on
    the common step grid, and each seed's final success rate (its last ``fraction`` of batches or episodes)."""
    rows = shaping.agent_rows(res, v)
    keep = [~np.isnan(res["steps"][a]) for a in rows]
    entry = dict(fields)
    for key in keys:
        entry[key] = [res[key][a][k].tolist() for a, k in zip(rows, keep)]
    x, ys = shaping.on_step_grid(res, v, "success")
    entry["grid_steps"] = x.tolist()
    entry["success_smoothed_mean"] = ys.mean(0).tolist()
    entry["final_success"] = [float(y.mean()) for y in shaping.final_values(res, v, "success", fraction)]
    return entry


def figure_data(results: dict, fraction: float = 0.1) -> dict:
    """The JSON of Figure 7: per maze, the setting, per variant every seed's curves, and the verdicts."""
    data = {}
    for env_name, res in results.items():
        cfg = res["config"]
        env = GridWorld.load(env_name)
        goal = int(res["goal"])
        maze = {"goal": goal, "goal_cell": env.cells[goal].tolist(),
                "goal_distance": int(env.distances(env.start)[goal]), "episode_length": cfg.episode_length,
                "episodes_per_batch": cfg.num_episodes, "num_batches": cfg.num_batches,
                "seeds": list(cfg.seeds), "representation_ids": [list(r) for r in cfg.representation_ids],
                "wall_s": float(res["wall_s"]), "variants": {}}
        for v in res["variants"]:
            maze["variants"][v] = variant_entry(res, v, shaping.CURVE_KEYS, fraction, label=shaping.LABELS[v],
                                                source=shaping.VARIANTS[v][0], kind=shaping.VARIANTS[v][1])
        maze["verdicts"] = [r for r in shaping.verdicts({env_name: res}, fraction)]
        maze["summary"] = shaping.describe(results, env_name, fraction)
        data[env_name] = maze
    return data


def gridworld_figure(results: dict, budget: str):
    """Figure 7's gridworld panels on their own: one column per maze, success and goal-task return."""
    fig, axes = plt.subplots(2, len(results), figsize=(5.2 * len(results), 7.6), squeeze=False)
    for row, (key, ylabel) in enumerate(PANELS):
        plot_shaping(axes[row], results, key, ylabel, titles=row == 0)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=8, frameon=False)
    seeds = len(next(iter(results.values()))["config"].seeds)
    fig.suptitle(f"Reward shaping from $s_0$ (Figure 7, gridworlds): mean and 95% band over {seeds} seeds, "
                 f"each smoothed by EMA 0.9 ({budget} budget)")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


MAZE_NAMES = {"pointmaze": "PointMaze", "antmaze": "AntMaze"}


def plot_sac(axes, result: dict, num_points: int = 100, smooth: float = 0.9, titles: bool = True):
    """A continuous maze's column: success (``axes[0]``) and goal-task return (``axes[1]``) of every
    variant, mean over seeds with its 95% band, against environment steps."""
    cfg = result["config"]
    for ax, (key, ylabel) in zip(axes, PANELS):
        for v in result["variants"]:
            x, ys = shaping.on_step_grid(result, v, key, num_points, smooth)
            color, ls = variant_style(v)
            final = [y.mean() for y in shaping.final_values(result, v, key, FINAL_FRACTION)]
            style.plot_band(ax, x, ys, color, f"{shaping_sac.LABELS[v]} (x{result['scales'][v]:g})", ls,
                            seeds="ends", ends=final)
        ax.set_xlabel("environment steps per agent")
        if key == "success":
            ax.axhline(1.0, color="k", lw=0.8, ls=(0, (1, 3)))
            ax.set_ylim(-0.03, 1.03)
        else:  # gamma^(t-1) of arrivals hundreds of steps in: small, so the axis follows the data
            ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    if titles:
        task = shaping_sac.maze_task(cfg.maze)
        along, straight = task.corridor.length, float(np.linalg.norm(task.goal_xy - task.s0_xy))
        axes[0].set_title(f"{MAZE_NAMES[cfg.maze]} (SAC): goal {along:g} m along the corridor, {straight:g} m "
                          f"through the wall;\nepisodes of {cfg.agent.episode_length} steps, success within "
                          f"{cfg.agent.eps:g} m", fontsize=10)


def sac_figure(result: dict, budget: str):
    """Figure 7's panel of a continuous maze on its own: success rate and goal-task return against steps."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    plot_sac(axes, result, titles=False)
    axes[0].set_ylabel(PANELS[0][1])
    axes[1].set_ylabel(PANELS[1][1])
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    cfg = result["config"]
    fig.suptitle(f"Reward shaping in the {MAZE_NAMES[cfg.maze]} (Figure 7): SAC, mean and 95% band over "
                 f"{len(cfg.seeds)} seeds, EMA 0.9 ({budget} budget, {cfg.agent.total_steps:,} steps per run; "
                 f"x: each variant's reward scale)", fontsize=10)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    return fig


def sac_data(result: dict, fraction: float = 0.1) -> dict:
    """The JSON of Figure 7's panel of a continuous maze: the setting, the reward-scale search, per variant
    every seed's curves (per episode) and its scale, and the verdicts."""
    cfg = result["config"]
    data = {"agent": {k: v for k, v in vars(cfg.agent).items() if k not in ("variant", "seed", "reward_scale",
                                                                              "representation")},
            "seeds": list(cfg.seeds), "search_seed": cfg.search_seed, "search_scales": list(cfg.search_scales),
            "search": [{"variant": v, "reward_scale": s, "success": sc[0], "progress": sc[1]}
                       for (v, s), sc in result["search"].items()],
            "representations": [{"source": src, "seed": seed, "from": w}
                                for (src, seed), w in result["representations"].items() if w],
            "wall_s": result["wall_s"], "variants": {}}
    for v in result["variants"]:
        source, kind = shaping_sac.VARIANTS[v]
        data["variants"][v] = variant_entry(result, v, shaping_sac.EPISODE_KEYS, fraction, label=shaping_sac.LABELS[v],
                                            source=source, kind=kind, reward_scale=result["scales"][v])
    data["verdicts"] = shaping.verdicts({cfg.maze: result}, fraction)
    data["summary"] = shaping.describe({cfg.maze: result}, cfg.maze, fraction, "episodes")
    return data


@register("fig7", "Figure 7: reward shaping with each representation (3 gridworlds; PointMaze and AntMaze "
                  "with SAC), success and return vs steps")
def fig7(budget: str):
    """Figure 7: success rate and goal-task return against environment steps, the three gridworlds, the
    PointMaze and the AntMaze (their book-budget runs are read from results/<maze>/shaping/)."""
    results = shaping.get_shaping(ENVS, budget=budget)
    sac = {maze: shaping_sac.get_sac_shaping(budget, maze) for maze in shaping_sac.MAZES}
    n = len(results) + len(sac)
    fig, axes = plt.subplots(2, n, figsize=(5.2 * n, 7.9), squeeze=False)
    for row, (key, ylabel) in enumerate(PANELS):
        plot_shaping(axes[row, :len(results)], results, key, ylabel, titles=row == 0)
    for col, result in enumerate(sac.values(), len(results)):
        plot_sac(axes[:, col], result)
    labels = {}
    for ax in (axes[0, 0], *axes[0, len(results):]):
        for h, label in zip(*ax.get_legend_handles_labels()):
            labels.setdefault(label, h)
    fig.legend(list(labels.values()), list(labels), loc="lower center", ncol=5, fontsize=7.5, frameon=False)
    seeds = len(next(iter(results.values()))["config"].seeds)
    fig.suptitle(f"Reward shaping from $s_0$ (Figure 7): mean and 95% band over {seeds} seeds ("
                 + ", ".join(f"{MAZE_NAMES[m]}: {len(r['config'].seeds)}" for m, r in sac.items())
                 + f"), each smoothed by EMA 0.9 ({budget} budget)")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig, dict(figure_data(results), **{maze: sac_data(result) for maze, result in sac.items()})
