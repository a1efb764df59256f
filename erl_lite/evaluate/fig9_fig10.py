"""Figures 9 and 10's verdicts: does removing the boredom term (beta' = 0) hurt, over seeds?

The ablation chapter compares the beta' = 0 runs of each maze with the default ERL runs, two sets of
runs with their own seeds, by the difference of their means and its bootstrap interval
(:func:`erl_lite.evaluate.verdict.difference_verdict`, each set resampled on its own):

* Figure 9 (non-uniform prior): the main check, exploration stops short (ERL's reach so far, as a
  fraction of the furthest distance, above beta' = 0's by more than :data:`REACH_MARGIN`); beside it,
  the representation stays incomplete (ERL's final dynamics rank above by more than :data:`RANK_MARGIN`);
* Figure 10 (uniform prior): the representation is less dynamics-aware (the rank, as above).

A claim over the three mazes needs every maze's main check (:func:`erl_lite.evaluate.verdict.all_of`).
"""
from __future__ import annotations

from . import verdict as V

REACH_MARGIN = 0.1
"""reach so far (fraction of the furthest distance) that counts as exploring further"""
RANK_MARGIN = 0.05
"""dynamics rank that counts as ordering the maze better"""
CHECKS = {"fig9": ("reach_fraction", "dynamics_rank"), "fig10": ("dynamics_rank",)}
"""per figure, the per-seed numbers compared: the main check first"""
MARGINS = {"reach_fraction": REACH_MARGIN, "dynamics_rank": RANK_MARGIN}


def maze_verdicts(summary: dict, maze: str, figure: str) -> dict:
    """{number: Verdict of ERL minus beta' = 0} for ``figure``'s checks on one maze of a figure's
    ``data["summary"]`` ({maze: {"ablation" | "default": {seed: final numbers}}})."""
    if figure not in CHECKS:
        raise ValueError(f"unknown figure {figure!r}; one of {', '.join(CHECKS)}")
    runs = summary[maze]
    return {key: V.difference_verdict([v[key] for v in runs["default"].values()],
                                      [v[key] for v in runs["ablation"].values()], MARGINS[key])
            for key in CHECKS[figure]}


def verdict(summary: dict, figure: str) -> tuple[str, dict]:
    """(the claim's class from every maze's main check, {maze: {number: Verdict}})."""
    per = {m: maze_verdicts(summary, m, figure) for m in summary}
    main = CHECKS[figure][0]
    return V.all_of([v[main] for v in per.values()]), per
