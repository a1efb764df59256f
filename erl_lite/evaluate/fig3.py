"""Figure 3's verdict: does each seed's representation order the maze by distance from s0?

The paper's Figure 3 shows one run per maze whose representation, once exploration has reached the far
end, orders the states by their BFS distance from s0. The book reads that as a claim about each run and
checks it per seed (:func:`seed_orders_maze`): the final dynamics rank at least :data:`RANK_MIN` and the
reach so far at least :data:`REACH_MIN` of the maze's furthest distance. Per maze, the fraction of seeds
that do it is a rate with a Wilson interval (:func:`erl_lite.evaluate.verdict.rate_verdict`); the claim,
"in all three mazes", needs every maze's rate (:func:`verdict`). The mean rank over seeds, with its
bootstrap interval, is the secondary number beside it.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from . import verdict as V

RANK_MIN = 0.9
"""Dynamics rank (Spearman rho with the BFS distance from s0) of a representation that orders the maze"""
REACH_MIN = 0.95
"""Reach so far (fraction of the maze's furthest BFS distance from s0) of a run that explored the maze"""


def seed_orders_maze(rank: float, reach_fraction: float) -> bool:
    """Whether one seed's run does what Figure 3 shows: rank >= RANK_MIN and reach >= REACH_MIN."""
    return bool(rank >= RANK_MIN and reach_fraction >= REACH_MIN)


def maze_verdict(ranks: Sequence[float], reach_fractions: Sequence[float]) -> V.Verdict:
    """The rate of seeds that order the maze ([n] final ranks, [n] reach fractions), with its interval."""
    if len(ranks) != len(reach_fractions):
        raise ValueError(f"one rank and one reach per seed, got {len(ranks)} and {len(reach_fractions)}")
    return V.rate_verdict([seed_orders_maze(r, f) for r, f in zip(ranks, reach_fractions)])


def verdict(per_maze: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> tuple[str, dict]:
    """Figure 3's class over the mazes and the per-maze verdicts: {maze: ([n] ranks, [n] reach fractions)}
    -> (class of :data:`erl_lite.evaluate.verdict.CLASSES`, {maze: Verdict})."""
    per = {m: maze_verdict(*v) for m, v in per_maze.items()}
    return V.all_of(list(per.values())), per


def mean_rank(ranks: Sequence[float]) -> V.Verdict:
    """The secondary number: the mean final rank over seeds, its bootstrap interval, against RANK_MIN."""
    return V.mean_verdict(np.asarray(ranks, float), margin=RANK_MIN)
