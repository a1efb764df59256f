"""The Laplacian representation (Lap-rep) of Wu et al. (2019), learned online from random walks.

The baseline of Section 4.1.2: the spectral graph-drawing objective
(:func:`erl_lite.losses.laplacian_loss`) trained on random-walk data collected
under one of the two start-state priors of Section 3 (Appendix B.1.1, last
paragraph: no policy, ``p_rw = 1``).

Data, as in Wu et al. (2019) but online: every update, ``N`` walkers run a
``K``-step uniformly random walk from the states the prior gives them; the
batch enters a replay buffer of the most recent ``buffer_batches`` batches.
The attractive term sees pairs ``(u, v) = (s_t, s_{t+k})`` of one walk with a
time lag ``k >= 1`` drawn from the truncated geometric law
``p(k) ∝ discount^(k-1)`` (Wu et al.'s ``sample_pairs``; the lag keeps the
eigenvectors, since ``sum_k w_k (I - P^k)`` has those of ``I - P``, and
multiplies the tiny eigen-gaps of a maze by about ``E[k]``). The orthonormality
term sees two independent states ``x, y`` drawn uniformly from the buffer.

The network is the MLP of Appendix B (one-hot -> 128 tanh -> 128 tanh -> d);
its first layer on a one-hot input is a row lookup, so the whole table
``phi(s)`` for every state is computed once per update and indexed.

Why ``beta = 0.05`` and the lag (measured on the U-maze, uniform prior, d = 2).
The maze's eigen-gaps are tiny (lambda_1 = 3.2e-4, lambda_2 = 1.3e-3), so the
attractive term's pull towards the eigenvectors is weak and does not depend
on beta, while the minibatch noise of the orthonormality penalty grows
linearly with beta. At a solution rotated 0.3 rad away from e_1, the gradient
along the rotation is 3.6e-3 with lag 1 and 3.2e-2 with ``discount = 0.9``,
and its per-batch std (B = 128) is 1.7 at beta = 5, 0.17 at 0.5, 0.017 at
0.05: a signal-to-noise ratio of 0.01 at beta = 5, 1.6 at beta = 0.05 (with
the lag). Training agrees: after 4000 updates beta = 5 gives alignment 0.07,
0.5 gives 0.77, 0.05 gives 0.998; beta = 5 with B = 1024 gives 0.81. Too
small a beta cannot hold the features' scale: the stationary scale is
``E[f_j^2] = 1 - lambda_j / (2 beta)`` (see the tests), and beta = 0.005 was
unstable (0.83). Without the lag (``discount = 0``) beta = 0.05 reaches 0.25.

    import erl_lite as erl
    from erl_lite.laprep import train
    out = train(erl.LapRepConfig(env="umaze", prior="uniform"))
    out["metrics"]["alignment"]
"""
from __future__ import annotations

import math
import time

import numpy as np
import torch
from torch import nn

from .config import LapRepConfig
from .envs.gridworld import GridWorld, random_actions, walk_together
from .envs.priors import make_prior
from .losses import laplacian_loss
from .metrics import dynamics_rank, laplacian_eigenvectors, subspace_alignment
from .networks import one_torch_thread, tanh


class LapRepNet(nn.Module):
    """phi: one-hot state -> 128 tanh -> 128 tanh -> d linear (Appendix B).

    The first layer acts on a one-hot code, so it is stored as an [n_states, hidden]
    table (the transposed weight of ``nn.Linear(n_states, hidden)``) and indexed.
    Initialised as ``nn.Linear`` does (uniform in ``±1/sqrt(fan_in)``), from ``generator``.
    """

    def __init__(self, n_states: int, dim: int, hidden: int, generator: torch.Generator):
        super().__init__()
        self.w1 = nn.Parameter(torch.empty(n_states, hidden))
        self.b1 = nn.Parameter(torch.empty(hidden))
        self.l2 = nn.Linear(hidden, hidden)
        self.l3 = nn.Linear(hidden, dim)
        with torch.no_grad():
            for w, b, fan_in in ((self.w1, self.b1, n_states), (self.l2.weight, self.l2.bias, hidden),
                                 (self.l3.weight, self.l3.bias, hidden)):
                bound = 1.0 / math.sqrt(fan_in)
                nn.init.uniform_(w, -bound, bound, generator=generator)
                nn.init.uniform_(b, -bound, bound, generator=generator)

    def forward(self, states: torch.Tensor | None = None) -> torch.Tensor:
        """phi(states): states [B] int64 -> [B, d]; ``None`` gives the table of every state [n_states, d]."""
        h = self.w1 if states is None else self.w1[states]
        h = tanh(h + self.b1)
        h = tanh(self.l2(h))
        return self.l3(h)


def sample_lags(max_lags: np.ndarray, discount: float, rng: np.random.Generator) -> np.ndarray:
    """Time lags k in 1..max_lag with ``p(k) = (1 - g) g^(k-1) / (1 - g^max_lag)`` (Wu et al., 2019).

    Inverse-CDF sampling of the truncated geometric law, ``g = discount``
    (``g = 0``: always 1, the plain transitions; ``g = 1``: uniform on 1..max_lag).

    Args:
        max_lags: [B] int >= 1, the largest lag each pair may take.
    Returns:
        [B] int64 lags.
    """
    max_lags = np.asarray(max_lags, dtype=np.int64)
    if max_lags.size and max_lags.min() < 1:
        raise ValueError("every max_lag must be >= 1")
    seeds = rng.random(max_lags.shape)
    if discount == 0.0:
        return np.ones_like(max_lags)
    if discount == 1.0:
        return 1 + np.floor(seeds * max_lags).astype(np.int64)
    k = np.floor(np.log1p(-(1.0 - discount ** max_lags) * seeds) / math.log(discount)).astype(np.int64)
    return 1 + np.minimum(k, max_lags - 1)


def sample_pairs(buffer: np.ndarray, batch_size: int, discount: float,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Draw the training pairs of one update from the replay buffer.

    Args:
        buffer: [M, K+1] states of M stored random walks of K steps.
        batch_size: number of (u, v) pairs and of (x, y) pairs.
        discount: time-lag parameter of :func:`sample_lags`.
    Returns:
        u, v: [B] lagged states of one walk (v = walk[t + k], u = walk[t]);
        x, y: [B] independent states, each uniform over the buffer's steps.
    """
    num_walks, length = buffer.shape
    walk = rng.integers(0, num_walks, batch_size)
    t = rng.integers(0, length - 1, batch_size)
    lag = sample_lags(length - 1 - t, discount, rng)
    u, v = buffer[walk, t], buffer[walk, t + lag]
    flat = buffer.reshape(-1)
    x = flat[rng.integers(0, flat.size, batch_size)]
    y = flat[rng.integers(0, flat.size, batch_size)]
    return u, v, x, y


def lag_law(max_lag: int, discount: float) -> np.ndarray:
    """p(k | max_lag) for k = 1..max_lag, the law :func:`sample_lags` draws from: [max_lag]."""
    k = np.arange(1, max_lag + 1)
    if discount == 0.0:
        return (k == 1).astype(np.float64)
    if discount == 1.0:
        return np.full(max_lag, 1.0 / max_lag)
    return (1 - discount) * discount ** (k - 1) / (1 - discount ** max_lag)


def lag_weights(horizon: int, discount: float) -> np.ndarray:
    """The law of the lag k of the pairs :func:`sample_pairs` draws from walks of ``horizon`` steps.

    A pair starts at t uniform in 0..K-1 and takes a lag from :func:`sample_lags` with
    ``max_lag = K - t``, so ``w_k = (1/K) sum_t p(k | max_lag = K - t)``. In expectation the
    attractive term then sees the Laplacian ``L_w = I - sum_k w_k P^k``: the eigenvectors of
    ``I - P``, with the eigenvalues ``1 - sum_k w_k (1 - lambda)^k``.

    Returns:
        [K] probabilities of k = 1..K (they sum to one).
    """
    if horizon < 1:
        raise ValueError(f"horizon must be >= 1, got {horizon}")
    w = np.zeros(horizon)
    for max_lag in range(1, horizon + 1):
        w[:max_lag] += lag_law(max_lag, discount) / horizon
    return w


def evaluate(embedding: np.ndarray, env: GridWorld, basis: np.ndarray) -> dict:
    """Alignment with the d smallest non-constant eigenvectors ``basis`` [n, d] and dynamics rank."""
    return {"alignment": subspace_alignment(embedding, basis),
            "dynamics_rank": dynamics_rank(embedding, env)}


class RandomWalkData:
    """The online random-walk data of Lap-rep (and of ALLO, :mod:`erl_lite.allo`).

    Every :meth:`collect`, the prior's N walkers run a K-step uniformly random walk
    (the first batch from ``prior.reset``, the next ones from ``prior.next_batch`` of
    where the walkers stopped); the walks enter a buffer of the ``buffer_batches``
    most recent batches, which :meth:`sample` draws the pairs of one update from.

    Args:
        cfg: a :class:`~erl_lite.config.RandomWalkConfig` (``prior``, ``num_walkers``,
            ``p_reset``, ``horizon`` K, ``buffer_batches``).
        env: the maze.
        rng: the run's generator; the walkers' first states are drawn from it now.
    """

    def __init__(self, cfg, env: GridWorld, rng: np.random.Generator):
        self.env, self.horizon = env, cfg.horizon
        self.prior = make_prior(cfg.prior, env, cfg.num_walkers, cfg.p_reset)
        self.capacity = cfg.buffer_batches * cfg.num_walkers
        self.buffer = np.empty((0, cfg.horizon + 1), dtype=np.int64)  # [M, K+1] walks
        self.states = self.prior.reset(rng)  # [N] where the next walks start
        self.num_batches = 0
        self.env_steps = 0

    def collect(self, rng: np.random.Generator) -> None:
        """Run one batch of N walks of K steps and add it to the buffer."""
        self.add(self.env.random_walk(self.begin(rng), self.horizon, rng))

    def begin(self, rng: np.random.Generator) -> np.ndarray:
        """The states [N] the next batch's walks start from (the prior's draws, from the second batch on)."""
        if self.num_batches:
            self.states = self.prior.next_batch(self.states, rng)
        return self.states

    def add(self, walks: np.ndarray) -> None:
        """Add one batch of walks [N, K+1] from :meth:`begin`'s states to the buffer."""
        self.states = walks[:, -1]
        self.num_batches += 1
        self.env_steps += walks.shape[0] * self.horizon
        self.buffer = np.concatenate([self.buffer, walks])[-self.capacity:]

    def sample(self, batch_size: int, discount: float,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, x, y), each [batch_size], from the buffer (:func:`sample_pairs`)."""
        return sample_pairs(self.buffer, batch_size, discount, rng)


class LapRepObjective:
    """What :func:`fit_online` needs of Lap-rep: the loss, the features, the metrics."""

    name = "Lap-rep"
    postfix = {"align": "alignment", "rank": "dynamics_rank"}

    def __init__(self, cfg: LapRepConfig, env: GridWorld):
        self.env, self.beta, self.num_outputs = env, cfg.beta, cfg.dim
        _, self.basis = laplacian_eigenvectors(env, cfg.dim)

    def loss(self, phi_u, phi_v, phi_x, phi_y) -> torch.Tensor:
        """:func:`~erl_lite.losses.laplacian_loss` on one batch ([B, d] each)."""
        return laplacian_loss(phi_u, phi_v, phi_x, phi_y, self.beta)

    def step_scale(self, update: int) -> float:
        """Factor on the step sizes at ``update``: 1, a constant Adam rate."""
        return 1.0

    def step(self, scale: float) -> None:
        """Nothing to update beside the network."""

    def embedding(self, table: np.ndarray) -> np.ndarray:
        """The representation [n_states, d]: every output."""
        return table

    def evaluate(self, table: np.ndarray) -> dict:
        """Alignment and dynamics rank of the features [n_states, d]."""
        return evaluate(table, self.env, self.basis)

    def final(self, table: np.ndarray) -> dict:
        """No end-of-run metrics beside :meth:`evaluate`'s."""
        return {}


@one_torch_thread
def train(cfg: LapRepConfig, progress: bool = True) -> dict:
    """Train the Laplacian representation online from random walks (Wu et al., 2019; Section 4.1.2).

    Args:
        cfg: the run's :class:`~erl_lite.config.LapRepConfig`.
        progress: show a tqdm progress bar.
    Returns:
        dict with ``embedding`` float32 [n_states, d]; ``snapshot_updates`` int [S];
        ``snapshots`` float32 [S, n_states, d] (evenly spaced, the last one final);
        ``history`` (a row every ``log_every`` updates: update, env_steps, loss,
        alignment, dynamics_rank, wall_s); ``metrics`` (final alignment,
        dynamics_rank, loss, env_steps, wall_s, cpu_s: this process's CPU seconds).
    Raises:
        RuntimeError: if the loss stops being finite.
    """
    return fit_online(cfg, LapRepObjective, progress, f"laprep {cfg.env} {cfg.prior} d={cfg.dim}")


def fit_online(cfg, make_objective, progress: bool, desc: str) -> dict:
    """The training loop of Lap-rep and ALLO for one run: :func:`fit_together` of one."""
    return fit_together([cfg], [make_objective], progress, desc)[0]


def fit_together(cfgs: list, make_objectives: list, progress: bool = True, desc: str | None = None) -> list[dict]:
    """The training loop of Lap-rep and ALLO: collect a batch, one Adam step on the objective's loss.

    R runs train in one loop: every run has its own generators, maze, walkers, network and
    objective, and draws its random numbers in the order it draws them alone; the walkers of
    every run step through one loop (:func:`~erl_lite.envs.gridworld.walk_together`), the R
    losses go through one backward pass (each network's gradient comes from its own loss only)
    and one Adam (a parameter group per run). So each run's result is the one it has alone, bit
    for bit (``tests/test_laprep.py``); what is shared is the per-call cost of numpy and torch.

    Args:
        cfgs: R :class:`~erl_lite.config.RandomWalkConfig` (a :class:`~erl_lite.config.LapRepConfig`
            or an :class:`~erl_lite.config.AlloConfig` each) with the same ``num_updates`` and ``horizon``.
        make_objectives: R ``(cfg, env) ->`` an object with ``name``, ``num_outputs``,
            ``postfix`` ({bar label: metric}), ``loss(phi_u, phi_v, phi_x, phi_y)``,
            ``step_scale(update)`` (the factor on Adam's ``cfg.lr`` at that update),
            ``step(scale)`` (after each Adam step), ``embedding(table)`` (the representation
            [n_states, d] of the network's outputs [n_states, out]), ``evaluate(table)``
            (the metrics of a history row) and ``final(table)`` (more metrics, at the end),
            as :class:`LapRepObjective`.
        desc: the progress bar's label.
    Returns:
        R result dicts as :func:`train`'s; ``metrics`` holds the last ``evaluate`` and ``final``.
        ``wall_s`` is the loop's; ``cpu_s`` is one run's share of this process's CPU seconds.
    """
    if len({(c.num_updates, c.horizon) for c in cfgs}) != 1:
        raise ValueError("runs that train together need the same num_updates and horizon, got "
                         + ", ".join(f"{c.env} ({c.num_updates}, K={c.horizon})" for c in cfgs))
    num_updates, horizon = cfgs[0].num_updates, cfgs[0].horizon
    start_time, start_cpu = time.time(), time.process_time()
    runs = [OnlineRun(cfg, make) for cfg, make in zip(cfgs, make_objectives)]
    optimizer = torch.optim.Adam([dict(params=r.phi.parameters(), lr=r.cfg.lr) for r in runs])

    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=num_updates, desc=desc if len(runs) == 1 else f"{len(runs)} runs: {desc or ''}")

    for update in range(1, num_updates + 1):
        # --- collect: N random walks of K steps from the prior's states, every run's walkers in one loop
        starts = [r.data.begin(r.rng) for r in runs]
        actions = [random_actions(len(s), horizon, r.rng) for s, r in zip(starts, runs)]
        for r, walks in zip(runs, walk_together([r.env for r in runs], starts, actions)):
            r.data.add(walks)

        # --- the objective's loss on lagged pairs (u, v) and independent states (x, y)
        losses = [r.loss() for r in runs]
        for r, loss in zip(runs, losses):
            if not torch.isfinite(loss):
                cfg = r.cfg
                raise RuntimeError(
                    f"{r.objective.name} loss is {loss.item()} at update {update} ({cfg.env}, {cfg.prior}, "
                    f"d={cfg.dim}, lr={cfg.lr}): the optimisation diverged; lower lr")
        scales = [r.objective.step_scale(update) for r in runs]
        for group, r, scale in zip(optimizer.param_groups, runs, scales):
            group["lr"] = r.cfg.lr * scale
        optimizer.zero_grad()
        (losses[0] if len(losses) == 1 else torch.stack(losses).sum()).backward()
        optimizer.step()
        for r, scale, loss in zip(runs, scales, losses):
            r.objective.step(scale)
            r.log(update, loss, time.time() - start_time, bar if len(runs) == 1 else None)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    wall, cpu = time.time() - start_time, (time.process_time() - start_cpu) / len(runs)
    return [r.result(wall, cpu) for r in runs]


class OnlineRun:
    """One run of :func:`fit_together`: its generators, maze, objective, network, data and logs."""

    def __init__(self, cfg, make_objective):
        # --- seeding: once, here; generators are passed down
        self.cfg, self.rng = cfg, np.random.default_rng(cfg.seed)
        gen = torch.Generator().manual_seed(cfg.seed)
        # --- environment, ground truth (in the objective), network
        self.env = _make_grid(cfg.env)
        self.objective = make_objective(cfg, self.env)
        self.phi = LapRepNet(self.env.n_states, self.objective.num_outputs, cfg.hidden, gen)
        self.snapshot_updates = np.unique(np.round(
            np.linspace(0, cfg.num_updates, cfg.num_snapshots + 1)[1:]).astype(np.int64))
        self.snapshots, self.history = [], []
        self.data = RandomWalkData(cfg, self.env, self.rng)

    def loss(self) -> torch.Tensor:
        """The objective's loss on one batch of pairs from the buffer."""
        u, v, x, y = self.data.sample(self.cfg.batch_size, self.cfg.discount, self.rng)
        table = self.phi()  # [n_states, out]
        idx = torch.from_numpy(np.stack([u, v, x, y]))
        return self.objective.loss(table[idx[0]], table[idx[1]], table[idx[2]], table[idx[3]])

    def log(self, update: int, loss: torch.Tensor, wall_s: float, bar) -> None:
        """Logging and snapshots after ``update``."""
        cfg = self.cfg
        if update % cfg.log_every == 0 or update == cfg.num_updates or update in self.snapshot_updates:
            with torch.no_grad():
                table = self.phi().numpy().astype(np.float32)
            if update in self.snapshot_updates:
                self.snapshots.append(self.objective.embedding(table))
            if update % cfg.log_every == 0 or update == cfg.num_updates:
                row = {"update": update, "env_steps": self.data.env_steps, "loss": float(loss.item()),
                       **self.objective.evaluate(table), "wall_s": wall_s}
                self.history.append(row)
                if bar is not None:
                    bar.set_postfix(loss=f"{row['loss']:.4f}",
                                    **{k: f"{row[m]:.3f}" for k, m in self.objective.postfix.items()})

    def result(self, wall_s: float, cpu_s: float) -> dict:
        """The run's result dict (:func:`train`)."""
        with torch.no_grad():
            table = self.phi().numpy().astype(np.float32)
        metrics = {**self.objective.evaluate(table), **self.objective.final(table), "loss": self.history[-1]["loss"],
                   "env_steps": self.data.env_steps, "wall_s": wall_s, "cpu_s": cpu_s}
        return {"embedding": self.objective.embedding(table), "snapshot_updates": self.snapshot_updates,
                "snapshots": np.stack(self.snapshots).astype(np.float32), "history": self.history,
                "metrics": metrics}


def _make_grid(name: str) -> GridWorld:
    """One of the paper's mazes by name, else a layout file (:meth:`GridWorld.load`)."""
    return GridWorld.load(name)
