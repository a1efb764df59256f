"""Lap-rep (Wu et al., 2019) in the PointMaze and the AntMaze: the baseline representation of Figure 7's continuous panels.

The objective and the pairs are the gridworld's (:mod:`erl_lite.laprep`):
:func:`erl_lite.losses.laplacian_loss` on pairs ``(u, v) = (s_t, s_{t+k})`` of one
random walk with a lag ``k`` drawn by :func:`erl_lite.laprep.sample_pairs`
(``p(k) ∝ discount^(k-1)``), and independent states ``x, y`` for the
orthonormality penalty, with the gridworld's hyperparameters (``beta = 0.05``,
``discount = 0.9``, Adam 1e-3, 128 pairs, d = 2; :class:`~erl_lite.config.LapRepConfig`
says how they were measured). What differs is the state: phi reads the point's
position (x, y), divided by the map's half-width as ERL's phi reads it
(:class:`erl_lite.domains.MujocoDomain`), through the Appendix B MLP on a real
input (:class:`erl_lite.networks.DenseMLP`, 2 -> 128 tanh -> 128 tanh -> d).

Data, offline, as Appendix B.2.1's second scheme (which, the paper says, gave the
same shaping results as the online one): ``num_batches`` batches of ``N`` walkers
running ERL's random policy mu (5 force values per axis, uniformly at random,
:func:`erl_lite.envs.mujoco_maze.random_walk`) for ``K`` steps, under one of
Section 3's priors (:func:`erl_lite.envs.mujoco_maze.apply_prior`):

* ``nonuniform``: every walker starts at s0; before each later batch it goes back
  to s0 with probability ``p_reset`` and otherwise carries on (ERL's PointMaze prior:
  ``p_reset = 0.2``, ``K = 200``, ``N = 32``);
* ``uniform``: before every batch every walker is put at rest at a uniform free
  position (the privileged reference).

78 batches of 32 x 200 steps are 499,200 transitions, the paper's 500,000. In the
AntMaze (:data:`ENV_SETTINGS`) the walkers are ERL's ants (half the torque range, only
falls and flips reset an ant to s0: ``MUJOCO_PRESETS["antmaze"]``), ``K = 500`` as
ERL's ant and 31 batches of 32 x 500 steps (496,000 transitions); a step on which an
ant fell and was put back at s0 is a teleport the random walk keeps (about one step
in a thousand at that setting: ``metrics["falls"]`` counts them). Then
``num_updates`` Adam steps on pairs drawn from the whole data set. Evaluation is
Figure 6's: phi on a grid of positions, ranked against the distance along the
corridor (:func:`erl_lite.domains.figure6_ranks`).

    from erl_lite.laprep_mujoco import MujocoLapRepConfig, train
    out = train(MujocoLapRepConfig(prior="uniform"))
    out["metrics"]["rank_far_end"]
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from . import config as C
from .domains import figure6_ranks
from .envs import mujoco_maze
from .laprep import sample_pairs
from .losses import laplacian_loss
from .networks import DenseMLP, one_torch_thread


@dataclass(frozen=True)
class MujocoLapRepConfig:
    """Lap-rep in a MuJoCo maze, from random walks under one prior (offline)."""

    env: str = "pointmaze"
    """the MuJoCo maze: pointmaze or antmaze (its walkers as ERL's, ENV_SETTINGS)"""
    prior: str = "nonuniform"
    """start-state prior: nonuniform (s0, p_reset) or uniform (uniform free positions before every batch)"""
    p_reset: float = 0.2
    """probability of a reset to s0 before a batch (ERL's PointMaze prior, Appendix B.2)"""
    horizon: int = 200
    """K: random-walk steps per batch (ERL's PointMaze K)"""
    num_walkers: int = 32
    """N: walkers per batch"""
    num_batches: int = 78
    """batches of N walks collected (78 x 32 x 200 = 499,200 transitions: Appendix B.2.1's 500,000)"""
    dim: int = 2
    """d: dimension of the representation (as ours)"""
    hidden: int = 128
    """width of the two tanh layers (Appendix B)"""
    beta: float = 0.05
    """weight of the orthonormality penalty (the gridworld's, LapRepConfig)"""
    lr: float = 1e-3
    """Adam learning rate (Wu et al., 2019)"""
    batch_size: int = 128
    """(u, v) pairs and (x, y) pairs per update (Wu et al., 2019)"""
    discount: float = 0.9
    """lag law p(k) ∝ discount^(k-1) of the pairs (Wu et al., 2019)"""
    num_updates: int = 10000
    """Adam steps on the data set"""
    num_snapshots: int = 5
    """embeddings saved at regular points of training"""
    log_every: int = 1000
    """updates between two rows of the history"""
    grid_spacing: float = 0.125
    """evaluation grid (m), Figure 6's (not a training setting)"""
    seed: int = 0
    """seed of every random generator of the run"""

    def __post_init__(self):
        C.check_choice(self, "env", ("pointmaze", "antmaze"))
        C.check_choice(self, "prior", ("uniform", "nonuniform"))
        C.check_probability(self, "p_reset")
        C.check_probability(self, "discount")
        for name in ("horizon", "num_walkers", "num_batches", "dim", "hidden", "batch_size", "num_updates",
                     "num_snapshots", "log_every"):
            C.check_positive_int(self, name)
        for name in ("beta", "lr", "grid_spacing"):
            C.check_non_negative(self, name)


# Adam steps: measured on seed 0, rank_far_end (Figure 6's rho from the goal end) was 0.981 / 0.989
# (non-uniform / uniform prior) after 2,000 updates, 0.9975 / 0.9979 after 4,000, 0.9987 / 0.9980 after
# 10,000 and 0.9987 / 0.9988 after 20,000 (non-uniform: 0.9987 after 40,000); we take 10,000 (about
# 100 s with the data collection on a loaded 2-core machine). Smoke: every code path in a second (8 walkers
# of 50 steps: the ant's 32 x 500 took 7 s a run to collect).
LAPREP_MUJOCO_BUDGET = {"smoke": dict(num_batches=2, num_updates=50, log_every=25, num_walkers=8, horizon=50),
                        "book": {}, "paper": {}}
# The AntMaze: ERL's K for the ant (Appendix B.2) and its Figure 6 grid; 31 x 32 x 500 = 496,000 transitions.
ENV_SETTINGS = {"pointmaze": {}, "antmaze": dict(horizon=500, num_batches=31, grid_spacing=0.5)}


def laprep_mujoco_preset(budget: str | None = None, prior: str = "nonuniform", seed: int = 0,
                         env: str = "pointmaze", **overrides) -> MujocoLapRepConfig:
    """The Lap-rep config of ``env`` at ``budget`` (smoke: 2 batches of 8 walks of 50 steps, 50 updates), then ``overrides``."""
    if env not in ENV_SETTINGS:
        raise ValueError(f"env must be one of {', '.join(ENV_SETTINGS)}, got {env!r}")
    size = {**ENV_SETTINGS[env], **LAPREP_MUJOCO_BUDGET[C.get_budget(budget)]}
    base = MujocoLapRepConfig(env=env, prior=prior, seed=seed, **size)
    return C.replace(base, **overrides)


def walker_task(env: str):
    """The task of ``env``'s walkers, as ERL's (:class:`erl_lite.domains.MujocoDomain` with MUJOCO_PRESETS)."""
    if env == "antmaze":
        from .envs.antmaze import ant_task

        return ant_task(C.MUJOCO_PRESETS["antmaze"]["unhealthy"])
    from .envs.pointmaze import PointMazeTask
    return PointMazeTask()


def make_walkers(cfg: MujocoLapRepConfig):
    """N walkers of ``cfg.env``, as ERL's (the ant with MUJOCO_PRESETS' torque range)."""
    if cfg.env == "antmaze":
        from .envs.antmaze import BatchedAnts
        return BatchedAnts(cfg.num_walkers, walker_task(cfg.env),
                           action_scale=C.MUJOCO_PRESETS["antmaze"]["action_scale"])
    from .envs.pointmaze import BatchedPoints
    return BatchedPoints(cfg.num_walkers)


def collect(cfg: MujocoLapRepConfig, rng: np.random.Generator) -> tuple[np.ndarray, int]:
    """The data set: [num_batches * N, K+1, 2] positions (m) of the random walks, batch after batch, and the
    number of falls (steps on which a walker was put back at s0)."""
    walkers = make_walkers(cfg)
    N, K = cfg.num_walkers, cfg.horizon
    walks = np.empty((cfg.num_batches * N, K + 1, 2))
    try:
        for b in range(cfg.num_batches):
            if b > 0 or cfg.prior == "uniform":  # the walkers start at s0; the prior moves them before a batch
                mujoco_maze.apply_prior(cfg.prior, walkers, cfg.p_reset, rng)
            walks[b * N:(b + 1) * N] = mujoco_maze.random_walk(walkers, K, rng)
        falls = walkers.num_unhealthy
    finally:
        walkers.close()
    return walks, falls


def laprep_step(phi, optimizer, feats: torch.Tensor, index: np.ndarray, cfg, rng: np.random.Generator,
                where: str) -> torch.Tensor:
    """One Adam step of Wu et al. (2019)'s objective (:func:`erl_lite.losses.laplacian_loss`) on
    ``cfg.batch_size`` lagged pairs (u, v) of one walk and independent pairs (x, y).

    Args:
        phi: the network, rows of ``feats`` [R, 2] -> [R, d]; ``index`` [M, K+1]: the walks as rows of
            ``feats`` (:func:`erl_lite.laprep.sample_pairs`' buffer); ``cfg``: anything with ``batch_size``,
            ``discount`` and ``beta``; ``where``: named in the error if the loss is not finite.
    Returns:
        the loss before the step.
    """
    u, v, x, y = sample_pairs(index, cfg.batch_size, cfg.discount, rng)
    f = phi(feats[torch.from_numpy(np.concatenate([u, v, x, y]))]).split(cfg.batch_size)
    loss = laplacian_loss(*f, cfg.beta)
    if not torch.isfinite(loss):
        raise RuntimeError(f"Lap-rep loss is {loss.item()} at {where}: the optimisation diverged; lower lr or beta")
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return loss


@one_torch_thread
def train(cfg: MujocoLapRepConfig, progress: bool = True) -> dict:
    """Collect the random walks of ``cfg``'s prior, then train Lap-rep on them.

    Returns:
        dict with ``grid_xy`` [M, 2] and ``embedding`` [M, d] (phi on Figure 6's grid),
        ``snapshot_updates`` [S], ``snapshots`` [S, M, d], ``trajectories`` [N, K+1, 2] (the last
        batch's walks), ``networks`` ({"phi": state dict of the DenseMLP}), ``history`` (a row every
        ``log_every`` updates: update, loss, rank_s0, rank_far_end, wall_s), ``metrics`` (final ranks,
        loss, env_steps, coverage of the data, wall_s).
    """
    # --- seeding: once, here
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    t0 = time.perf_counter()

    # --- the data set and what phi reads of it
    task = walker_task(cfg.env)
    scale = task.geometry.x_center  # positions / scale lie in [-1, 1], as ERL's phi reads them
    walks, falls = collect(cfg, rng)
    collect_s = time.perf_counter() - t0
    feats = torch.as_tensor((walks.reshape(-1, 2) / scale).astype(np.float32))  # row = walk * (K+1) + t
    index = np.arange(len(feats)).reshape(walks.shape[:2])  # the walks as rows of feats: sample_pairs' buffer
    grid_xy = task.geometry.grid(cfg.grid_spacing, margin=task.geometry.scaling / 8)
    grid_in = torch.as_tensor((grid_xy / scale).astype(np.float32))
    cells, cell_index = mujoco_maze.coverage_cells(task)
    coverage = len(mujoco_maze.cells_visited(task, cell_index, walks)) / len(cells)

    # --- phi and Adam
    phi = DenseMLP(2, cfg.dim, cfg.hidden, gen)
    optimizer = torch.optim.Adam(phi.parameters(), lr=cfg.lr)
    snapshot_updates = np.unique(np.round(np.linspace(0, cfg.num_updates, cfg.num_snapshots + 1)[1:]).astype(int))
    snapshots, history = [], []

    def embedding() -> np.ndarray:
        with torch.no_grad():
            return phi(grid_in).numpy().astype(np.float32)

    from tqdm.auto import tqdm
    for update in tqdm(range(1, cfg.num_updates + 1), disable=not progress, desc=f"laprep {cfg.env} {cfg.prior}"):
        # --- Laplacian loss on lagged pairs (u, v) of one walk and independent states (x, y)
        loss = laprep_step(phi, optimizer, feats, index, cfg, rng, f"update {update} ({cfg.env}, {cfg.prior})")

        # --- logging and snapshots
        if update in snapshot_updates:
            snapshots.append(embedding())
        if update % cfg.log_every == 0 or update == cfg.num_updates:
            ranks = figure6_ranks(grid_xy, embedding(), task)
            history.append(dict(update=update, loss=float(loss.item()), rank_s0=ranks["s0"],
                                rank_far_end=ranks["far_end"], wall_s=time.perf_counter() - t0))

    final = embedding()
    ranks = figure6_ranks(grid_xy, final, task)
    metrics = dict(rank_s0=ranks["s0"], rank_far_end=ranks["far_end"], loss=history[-1]["loss"],
                   env_steps=int(walks.shape[0] * cfg.horizon), falls=int(falls), coverage=float(coverage),
                   collect_s=collect_s,
                   wall_s=time.perf_counter() - t0)
    return dict(grid_xy=grid_xy.astype(np.float32), embedding=final, snapshot_updates=snapshot_updates,
                snapshots=np.stack(snapshots), trajectories=walks[-cfg.num_walkers:].astype(np.float32),
                networks={"phi": {k: v.detach().clone() for k, v in phi.state_dict().items()}},
                history=history, metrics=metrics)
