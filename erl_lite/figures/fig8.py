"""Figure 8: frozen skills against Deep Covering Options, sparse reward (gridworlds and MuJoCo).

Success rate (top row) and the closest distance to g reached in an episode
(bottom row: BFS steps in a gridworld, metres along the corridor in a MuJoCo
maze) of a high-level policy that may only call 8 frozen low-level policies
(:mod:`erl_lite.evaluate.hierarchy`, :mod:`erl_lite.evaluate.hierarchy_mujoco`),
against high-level episodes: mean over seeds with 95% bands, each seed's curve
smoothed by an EMA of 0.9 first, as in the paper. Ours and DCO, each also called
uniformly at random (dotted: the floor). The PointMaze and AntMaze columns read
the stored runs of ``python -m erl_lite hierarchy`` at the book budget
(``results/<maze>/fig8``); AntMaze has no DCO (chapter 11 says why).

The JSON holds every seed's unsmoothed curves per variant, the smoothed
means, the setting of each maze and the verdicts of
:func:`erl_lite.evaluate.hierarchy.verdicts`.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..evaluate import hierarchy as H
from ..evaluate import hierarchy_mujoco as HM
from . import register, style

MUJOCO_TITLES = {"pointmaze": "PointMaze", "antmaze": "AntMaze"}

VARIANT_STYLES = {"ours": (style.COLORS["erl"], "-"), "dco": ("#9467bd", "-"),
                  "ours-random": (style.COLORS["erl"], ":"), "dco-random": ("#9467bd", ":")}
PANELS = (("success", "success rate\n(fraction of episodes reaching $g$)"),
          ("closest", "closest distance to $g$ in an episode\n(BFS steps; MuJoCo: m along the corridor)"))


def plot_hierarchy(axes, results: dict, key: str = "success", ylabel: str = "",
                   smooth: float = 0.9, titles: bool = True):
    """One panel per maze: each variant's smoothed mean over seeds and 95% band."""
    for ax, (env_name, res) in zip(axes, results.items()):
        E = res["config"].num_episodes
        x = E * np.arange(1, res[key].shape[1] + 1)
        for v in getattr(res["config"], "variants", H.VARIANTS):
            color, ls = VARIANT_STYLES[v]
            style.plot_band(ax, x, H.ema(res[key][H.agent_rows(res, v)], smooth), color,
                            H.LABELS[v], ls)
        if titles and env_name in MUJOCO_TITLES:
            ax.set_title(f"{MUJOCO_TITLES[env_name]}: $g$ {res['goal_distance']:.1f} m along "
                         f"the corridor, {res['L']} calls of {res['c']} steps", fontsize=10)
        elif titles:
            ax.set_title(f"{style.MAZE_TITLES.get(env_name, env_name)}: $g$ "
                         f"{res['goal_distance']} steps from $s_0$, "
                         f"{res['L']} calls of {res['c']} steps", fontsize=10)
        ax.set_xlabel("high-level episodes")
        if key == "success":
            ax.set_ylim(-0.03, 1.03)
        else:
            ax.set_ylim(-1, 1.05 * res["goal_distance"])
    axes[0].set_ylabel(ylabel)


def figure_data(results: dict, smooth: float = 0.9) -> dict:
    """The JSON of Figure 8: per maze, the setting, per variant every seed's curves."""
    data = {}
    for env_name, res in results.items():
        cfg = res["config"]
        maze = dict(goal=int(res["goal"]), goal_distance=res["goal_distance"],
                    call_length=res["c"], num_calls=res["L"],
                    episodes_per_batch=cfg.num_episodes, num_batches=cfg.num_batches,
                    seeds=list(cfg.seeds), dco_samples=cfg.dco_samples,
                    skill_updates=cfg.skill_updates, wall_s=float(res["wall_s"]),
                    skills_s=float(res["skills_s"]), variants={})
        for v in H.VARIANTS:
            rows = H.agent_rows(res, v)
            maze["variants"][v] = {
                "label": H.LABELS[v],
                **{k: res[k][rows].tolist() for k in H.CURVE_KEYS},
                **{f"{k}_smoothed_mean": H.ema(res[k][rows], smooth).mean(0).tolist()
                   for k in H.CURVE_KEYS}}
        maze["verdicts"] = [{k: v.to_dict() if hasattr(v, "to_dict") else v for k, v in row.items()}
                            for row in H.verdicts({env_name: res})]
        data[env_name] = maze
    return data


def mujoco_figure_data(results: dict, smooth: float = 0.9) -> dict:
    """The JSON of Figure 8's MuJoCo columns: per maze, the setting, the measures of the
    low-level sets, per variant every seed's curves, and the verdicts."""
    data = {}
    for env_name, res in results.items():
        cfg = res["config"]
        maze = dict(goal_distance_m=res["goal_distance"], call_length=cfg.call_length,
                    num_calls=cfg.num_calls, episodes_per_batch=cfg.num_episodes,
                    num_batches=cfg.num_batches, seeds=list(cfg.seeds), dco_budget=cfg.dco_budget,
                    wall_s=float(res["wall_s"]), measures=res["measures"], variants={})
        for v in cfg.variants:
            rows = HM.agent_rows(res, v)
            maze["variants"][v] = {
                "label": HM.LABELS[v],
                **{k: res[k][rows].tolist() for k in H.CURVE_KEYS},
                **{f"{k}_smoothed_mean": H.ema(res[k][rows], smooth).mean(0).tolist()
                   for k in H.CURVE_KEYS}}
        maze["verdicts"] = HM.verdicts({env_name: res})
        data[env_name] = maze
    return data


def draw_low_level(axes, res: dict, starts=(0, 1, 2), colors=None):
    """Where each low-level policy goes: for ``axes`` (one per set in ``res["trajectories"]``),
    one 200-step call of each of the 8 from s0 and two uniform start states (seed 0's sets),
    a dot at the start, a cross where each call ends."""
    from ..envs.mujoco_maze import draw_maze

    task = HM.make_walkers(res["config"].env, 1, HM.erl_result(res["config"].env, 0)).task
    colors = colors or [f"C{k}" for k in range(8)]
    for ax, (name, traj) in zip(axes, res["trajectories"].items()):
        paths = [traj[i, k] for i in starts for k in range(8)]
        draw_maze(ax, task, paths, [colors[k] for _ in starts for k in range(8)], lw=1.2)
        for i in starts:
            ax.plot(*traj[i, 0, 0], "ko", ms=4, zorder=5)
            ax.plot(traj[i, :, -1, 0], traj[i, :, -1, 1], "x", color="k", ms=4, zorder=5)
        ax.set_title(f"{MUJOCO_TITLES[res['config'].env]}: {HM.LABELS[name]}", fontsize=9)
    return axes


def draw_figure(results: dict, budget: str, mujoco: dict | None = None):
    """The figure of :func:`fig8` from :func:`erl_lite.evaluate.hierarchy.get_hierarchy` and
    (``mujoco``) :func:`erl_lite.evaluate.hierarchy_mujoco.get_mujoco_hierarchy` per maze."""
    results = {**results, **(mujoco or {})}
    n = len(results)
    fig, axes = plt.subplots(2, n, figsize=(5.2 * n, 7.6), squeeze=False)
    for row, (key, ylabel) in enumerate(PANELS):
        plot_hierarchy(axes[row], results, key, ylabel, titles=row == 0)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    seeds = len(next(iter(results.values()))["config"].seeds)
    fig.suptitle("Frozen skills vs DCO options, sparse reward from $s_0$ (Figure 8): "
                 f"mean and 95% band over {seeds} seeds, EMA 0.9 ({budget} budget)")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def mujoco_results(budget: str, envs=("pointmaze", "antmaze")) -> dict:
    """{maze: Figure 8's MuJoCo runs} at ``budget``: the stored ones at the book budget (trained in
    memory at smoke; at book, a maze whose runs are not stored is left out with a printed note)."""
    out = {}
    for e in envs:
        stored = HM.stored_dir(e)
        if budget != "smoke" and (stored is None or not (stored / "measures.json").is_file()):
            print(f"note: no stored Figure 8 runs for {e}: run python -m erl_lite hierarchy --env {e} "
                  f"--budget {budget} --out results/{HM.STORED_DIR[e]}")
            continue
        out[e] = HM.get_mujoco_hierarchy(e, budget)
    return out


@register("fig8", "Figure 8: a high-level policy over 8 frozen skills or 8 DCO options, "
                  "sparse reward (gridworlds, PointMaze, AntMaze)")
def fig8(budget: str):
    """Figure 8: success and closest distance vs high-level episodes, every maze."""
    results = H.get_hierarchy(budget=budget)
    mujoco = mujoco_results(budget)
    data = dict(figure_data(results), **mujoco_figure_data(mujoco))
    return draw_figure(results, budget, mujoco), data
