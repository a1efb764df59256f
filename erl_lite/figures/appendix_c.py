"""Appendix C: the switching utility of the boredom term, measured from a run.

The ablation chapter plots :func:`switching_utility` over the default U-maze runs.
"""
from __future__ import annotations

import numpy as np

from ..envs.gridworld import GridWorld
from ..progression import history_array


def switching_utility(result: dict, env: GridWorld, skill_length: int) -> dict:
    """Appendix C, measured from a run's history and snapshots.

    Early on a skill is close to a random walk: its entropy is near ln 4 and its
    boredom term (eq. 5, squared steps) per step is about the attractive term of
    eq. (4) per random-walk step, so it acts as extra attraction. Later a trained
    skill moves consistently and its per-step length in phi exceeds a random walk's.

    Returns:
        dict of arrays over the snapshots: ``updates``, ``entropy_low`` (history, nearest row),
        ``boredom_per_step`` (history ``loss_boredom`` / c) and ``rw_step`` (mean
        ``||phi(s) - phi(s')||^2`` of one uniformly random move, averaged over the states
        reached so far, from the snapshot), and their ``ratio``.
    """
    x, ent = history_array(result, "entropy_low")
    _, bored = history_array(result, "loss_boredom")
    _, reach = history_array(result, "reach")
    best = np.maximum.accumulate(reach)
    dist = env.distances(env.start)
    out = dict(updates=[], entropy_low=[], boredom_per_step=[], rw_step=[])
    for u, e in zip(result["snapshot_updates"], result["snapshots"]):
        i = max(int(np.searchsorted(x, u, side="right")) - 1, 0)
        seen = dist <= best[i]
        step = ((e[env.transitions] - e[:, None, :]) ** 2).sum(-1).mean(1)  # [n]: E_a ||phi(s') - phi(s)||^2
        out["updates"].append(int(u))
        out["entropy_low"].append(float(ent[i]))
        out["boredom_per_step"].append(float(bored[i]) / skill_length)
        out["rw_step"].append(float(step[seen].mean()))
    out = {k: np.array(v) for k, v in out.items()}
    out["ratio"] = out["boredom_per_step"] / np.maximum(out["rw_step"], 1e-12)
    return out
