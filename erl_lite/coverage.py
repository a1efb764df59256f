"""Random-walk coverage: why the non-uniform prior is a problem (Section 1 and 3).

A uniformly random walk of n steps from s0 spreads over about sqrt(n) cells of
a corridor, so data collected from a fixed start stays near it. These
functions measure that on the batched walkers, and fit the exponent.

Coverage here means the states that plain random walks visit, with no learning
(chapter 1, ``book/01_nonuniform_prior``). Not the coverage logged during
training: on a gridworld, :class:`erl_lite.metrics.CoverageTracker` (fraction of
states visited in the last updates); in a MuJoCo maze, the fraction of
free-space cells visited since the start
(:func:`erl_lite.envs.mujoco_maze.coverage_cells`).
"""
from __future__ import annotations

import numpy as np

from .config import COVERAGE_BUDGETS, get_budget
from .envs.gridworld import GridWorld
from .envs.priors import make_prior


def coverage_settings(budget: str | None = None) -> dict:
    """Walkers, longest walk and batches of the coverage experiment at ``budget`` (config.COVERAGE_BUDGETS)."""
    return dict(COVERAGE_BUDGETS[get_budget(budget)])


def walk_lengths(max_length: int, per_octave: int = 2) -> np.ndarray:
    """Log-spaced walk lengths 1 .. max_length (unique ints)."""
    num = int(np.log2(max_length) * per_octave) + 1
    return np.unique(np.round(np.logspace(0, np.log2(max_length), num, base=2)).astype(int))


def random_walk_coverage(env: GridWorld, starts: np.ndarray, lengths: np.ndarray,
                         rng: np.random.Generator) -> dict:
    """Random-walk coverage (chapter 1): what N uniformly random walks visit after each number of steps in ``lengths``.

    Each walk counts from its own start; no learning, no window (compare
    :class:`erl_lite.metrics.CoverageTracker` and
    :func:`erl_lite.envs.mujoco_maze.coverage_cells`, the coverages logged in training).

    Args:
        starts: [N] start states, one per walker.
        lengths: [M] increasing step counts at which to measure.
    Returns:
        dict of [M] arrays: ``distinct`` (mean distinct states per walk),
        ``union`` (fraction of all states visited by at least one walk) and
        ``reach`` (mean furthest BFS distance from s0 per walk).
    """
    lengths = np.asarray(lengths, dtype=int)
    n = len(starts)
    dist0 = env.distances(env.start)
    visited = np.zeros((n, env.n_states), dtype=bool)
    rows = np.arange(n)
    state = np.asarray(starts, dtype=np.int64).copy()
    visited[rows, state] = True
    furthest = dist0[state].copy()
    out = {k: np.zeros(len(lengths)) for k in ("distinct", "union", "reach")}
    actions = rng.integers(0, 4, size=(int(lengths.max()), n))
    j = 0
    for t in range(1, int(lengths.max()) + 1):
        state = env.transitions[state, actions[t - 1]]
        visited[rows, state] = True
        np.maximum(furthest, dist0[state], out=furthest)
        while j < len(lengths) and lengths[j] == t:
            out["distinct"][j] = visited.sum(1).mean()
            out["union"][j] = visited.any(0).mean()
            out["reach"][j] = furthest.mean()
            j += 1
    return out


def fit_power_law(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares fit of ``log y = a log x + log b``: returns (exponent a, prefactor b)."""
    a, logb = np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)
    return float(a), float(np.exp(logb))


def visitation(env: GridWorld, prior: str, num_walkers: int, horizon: int, num_batches: int,
               rng: np.random.Generator, p_reset: float = 0.3) -> np.ndarray:
    """Visit counts [n_states] of random walks collected in batches under a prior.

    Each of ``num_batches`` batches starts the walkers as the prior says
    (uniformly at random, or where they stopped with a reset to s0 of
    probability ``p_reset``) and walks them ``horizon`` steps.
    """
    walkers = make_prior(prior, env, num_walkers, p_reset)
    counts = np.zeros(env.n_states, dtype=np.int64)
    state = walkers.reset(rng)
    for _ in range(num_batches):
        state = walkers.next_batch(state, rng)
        traj = env.random_walk(state, horizon, rng)
        counts += np.bincount(traj.ravel(), minlength=env.n_states)
        state = traj[:, -1]
    return counts
