"""Figure 3's verdict: does each seed's representation order the maze by distance from s0?

The paper's Figure 3 shows one run per maze whose representation, once exploration has reached the far
end, orders the states by their BFS distance from s0. The book reads that as a claim about each run:

* the **main check**, per seed (:func:`seed_orders_maze`): the final dynamics rank (Spearman rho of the
  distances in phi from s0 with the BFS distances) at least :data:`RANK_MIN`. A rank that high needs the
  whole maze in the data, so it also says that exploration got there;
* beside it (:func:`seed_explores_maze`), the book's strict measure of exploring *from s0*: the reach so
  far, the furthest BFS distance a walker starting a batch at s0 reached within that batch, at least
  :data:`REACH_MIN` of the maze's furthest (walkers that carry on from an earlier batch, which the
  coverage counts, do not count here).

Per maze, the fraction of seeds that pass is a rate with a Wilson interval
(:func:`erl_lite.evaluate.verdict.rate_verdict`); the claim, "in all three mazes", needs every maze's
main rate (:func:`verdict`).
"""
from __future__ import annotations

from typing import Mapping, Sequence

from . import verdict as V

RANK_MIN = 0.9
"""Dynamics rank of a representation that orders the maze"""
REACH_MIN = 0.95
"""Reach so far (fraction of the maze's furthest BFS distance from s0) of a run that explored from s0"""


def seed_orders_maze(rank: float) -> bool:
    """The main check on one seed's run: its final dynamics rank is at least RANK_MIN."""
    return bool(rank >= RANK_MIN)


def seed_explores_maze(reach_fraction: float) -> bool:
    """The secondary check on one seed's run: its reach so far is at least REACH_MIN of the furthest."""
    return bool(reach_fraction >= REACH_MIN)


def maze_verdicts(ranks: Sequence[float], reach_fractions: Sequence[float]) -> dict:
    """{"orders": the rate of seeds whose phi orders the maze, "explores": the rate whose reach gets
    there} from [n] final ranks and [n] reach fractions, each with its interval."""
    if len(ranks) != len(reach_fractions):
        raise ValueError(f"one rank and one reach per seed, got {len(ranks)} and {len(reach_fractions)}")
    return {"orders": V.rate_verdict([seed_orders_maze(r) for r in ranks]),
            "explores": V.rate_verdict([seed_explores_maze(f) for f in reach_fractions])}


def verdict(per_maze: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> tuple[str, dict]:
    """Figure 3's class over the mazes (every maze's main check) and the per-maze verdicts:
    {maze: ([n] ranks, [n] reach fractions)} -> (class, {maze: :func:`maze_verdicts`})."""
    per = {m: maze_verdicts(*v) for m, v in per_maze.items()}
    return V.all_of([v["orders"] for v in per.values()]), per
