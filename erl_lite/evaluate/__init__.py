"""Evaluating a frozen representation on a goal-reaching task (Section 4.1.2, Appendix B.1.2).

* :mod:`.task`: the task (one goal per maze, sparse reward, 100-step episodes),
  :class:`EvalConfig`, the batched episode runner and the A2C-MC trainer;
* :mod:`.lfa`: linear function approximation, a linear critic on phi (Figure 4);
* :mod:`.control`: a deep actor-critic on phi (Figure 5);
* :mod:`.protocol`: the representations compared, their normalisation, cached
  evaluation curves in parallel processes.

Figures 4 and 5 are drawn by :mod:`erl_lite.figures.fig4_fig5`.
"""
from .task import GOALS, EvalConfig, eval_preset, goal_state, run_episodes, train_agent  # noqa: F401
