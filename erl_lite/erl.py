"""Algorithm 1: exploration-driven representation learning in the non-uniform prior setting.

Each update collects one batch with N walkers stepping together, then takes one
A2C step on (pi_hi, pi_low) (Algorithm 1, line 15) and one step on phi for
eq. (6) (line 16). Before a batch every walker is sent back to s0 with
probability ``p_reset`` (the uniform prior instead draws every start uniformly);
then, with probability ``p_rw``, it runs L random walks of c steps (-> D_mu),
else L consecutive skills of c steps (-> D_s).

Speed: the walkers are an index array and a step is ``transitions[s, a]``; the
policies do not change during a batch, so their action probabilities at every
(state, direction) pair come from one forward per update and the time loop only
does numpy look-ups (:func:`collect`); a batch of random walks only (``p_rw = 1``)
skips that forward, since mu ignores the policies. phi is likewise evaluated once
on every state and indexed.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from .agent import HierarchicalAgent, high_level_rewards, low_level_rewards
from .config import ERLConfig, to_dict
from .envs.gridworld import MAP_NAMES, GridWorld
from .envs.priors import make_prior
from .losses import boredom_loss, representation_loss
from .metrics import CoverageTracker, dynamics_rank, pairwise_rank, reach
from .networks import Representation, one_torch_thread


@dataclass
class Batch:
    """One batch of Algorithm 1 (lines 4-14) for N walkers.

    Attributes:
        states: [N, L*c + 1] states visited by each walker.
        dirs: [N, L] directions sampled by pi_hi (meaningless on random-walk rows).
        actions: [N, L*c] moves taken.
        is_rw: [N] bool, True where the walker ran the random policy mu.
    """

    states: np.ndarray
    dirs: np.ndarray
    actions: np.ndarray
    is_rw: np.ndarray


def load_env(name: str) -> GridWorld:
    """A built-in maze by name, else a layout file."""
    return GridWorld.from_name(name) if name in MAP_NAMES else GridWorld.from_file(name)


def sample(cdf: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF sampling: cdf [N, A] rows (last entry 1), u [N] uniforms -> [N] indices."""
    return np.minimum((cdf < u[:, None]).sum(1), cdf.shape[1] - 1)


def collect(transitions: np.ndarray, starts: np.ndarray, is_rw: np.ndarray, probs_hi: np.ndarray,
            probs_low: np.ndarray, skill_length: int, num_skills: int,
            rng: np.random.Generator) -> Batch:
    """Run N walkers for L*c steps at once: random walks where ``is_rw``, skills elsewhere.

    Args:
        transitions: [n_states, 4] next state per (state, action).
        starts: [N] start states.
        is_rw: [N] bool, walkers that follow the uniformly random policy mu.
        probs_hi: [n_states, |Omega|] pi_hi(delta | s).
        probs_low: [n_states, |Omega|, 4] pi_low(a | s, delta).
        skill_length, num_skills: c and L.
    Returns:
        The :class:`Batch`.
    """
    c, L, N = skill_length, num_skills, len(starts)
    K, D, n = c * L, probs_hi.shape[1], transitions.shape[0]
    cdf_hi = np.cumsum(probs_hi, -1)
    cdf_low = np.cumsum(probs_low, -1).reshape(-1, 4)  # row s * D + delta
    cdf_hi[:, -1] = cdf_low[:, -1] = 1.0
    u_hi, u_low = rng.random((L, N)), rng.random((K, N))
    mu_actions = rng.integers(0, 4, size=(K, N))
    # A walker is tracked by its row s * D + delta, which a move maps to the next row (delta kept
    # within a skill), and a move is drawn as sample(cdf_low[row], u) without the last column:
    # u < 1 = cdf[:, -1], so it never counts. Fewer numpy calls per step, the same draws.
    next_row = ((transitions * D)[:, None, :] + np.arange(D)[None, :, None]).reshape(n * D, 4)
    cdf3 = np.ascontiguousarray(cdf_low[:, :3])
    u3 = u_low[:, :, None]
    rows = np.empty((K + 1, N), dtype=np.int64)
    dirs = np.empty((N, L), dtype=np.int64)
    actions = np.empty((K, N), dtype=np.int64)
    s = starts
    for k in range(L):
        delta = dirs[:, k] = sample(cdf_hi[s], u_hi[k])
        row = rows[k * c] = s * D + delta
        for t in range(k * c, (k + 1) * c):
            a = actions[t] = np.where(is_rw, mu_actions[t], (cdf3[row] < u3[t]).sum(1))
            row = rows[t + 1] = next_row[row, a]
        s = row // D
    states, actions = np.ascontiguousarray((rows // D).T), np.ascontiguousarray(actions.T)
    return Batch(states, dirs, actions, is_rw)


def snapshot_points(num_updates: int, num_snapshots: int) -> np.ndarray:
    """[S] updates after which phi is saved: ``num_snapshots`` evenly spaced, the last one included."""
    points = np.linspace(num_updates / num_snapshots, num_updates, num_snapshots).round().astype(int)
    return np.unique(np.clip(points, 1, num_updates))


def check_finite(value: torch.Tensor, name: str, update: int) -> None:
    """Raise a RuntimeError naming the loss and the update if ``value`` is NaN or infinite."""
    if not torch.isfinite(value):
        raise RuntimeError(f"the {name} loss is {value.item()} at update {update}: training diverged "
                           "(check lr, beta and boredom_weight)")


def save_checkpoint(path: Path, state: dict) -> None:
    """Write ``state`` (networks, optimisers, generators, walkers, logs) atomically to ``path``."""
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


class PhaseClock:
    """Adds the seconds since the previous call to ``timings[name]`` (does nothing if ``timings`` is None)."""

    def __init__(self, timings: dict | None):
        self.timings, self.last = timings, time.perf_counter()

    def __call__(self, name: str | None = None) -> None:
        if self.timings is not None:
            now = time.perf_counter()
            if name is not None:
                self.timings[name] = self.timings.get(name, 0.0) + now - self.last
            self.last = now


@one_torch_thread
def train(cfg: ERLConfig, progress: bool = True, checkpoint: str | os.PathLike | None = None,
          checkpoint_every: int = 200, timings: dict | None = None) -> dict:
    """Algorithm 1 for ``cfg.num_updates`` updates.

    Args:
        cfg: the run's config.
        progress: show a tqdm bar.
        checkpoint: a file to save the whole training state to every ``checkpoint_every``
            updates; if it exists when training starts, training resumes from it (and
            ends with the same result as an uninterrupted run). It is deleted at the end.
        timings: if a dict, the seconds spent in each phase (tables, collect, a2c,
            representation, logging) are added to it (``benchmarks/erl_update.py``).
    Returns:
        dict with ``embedding`` [n_states, d] float32, ``snapshot_updates`` [S] int,
        ``snapshots`` [S, n_states, d] float32, ``history`` (a dict every
        ``cfg.log_every`` updates) and ``metrics`` (the final row, plus
        ``pairwise_rank`` and ``ms_per_update``).
    """
    # --- seeding: every random draw below comes from these two generators
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)

    # --- environment, prior, networks
    env = load_env(cfg.env)
    prior = make_prior(cfg.prior, env, cfg.num_walkers, cfg.p_reset)
    c, L, N = cfg.skill_length, cfg.num_skills, cfg.num_walkers
    phi_net = Representation(env.n_states, cfg.dim, cfg.hidden, generator=gen)
    agent = HierarchicalAgent(env.n_states, c, L, cfg.num_directions, cfg.hidden, generator=gen, dim=cfg.dim)
    opt_phi = torch.optim.RMSprop(phi_net.parameters(), lr=cfg.lr)
    opt_agent = torch.optim.RMSprop(agent.parameters(), lr=cfg.lr)
    omega = agent.omega
    boredom_weight = cfg.boredom_weight * cfg.boredom_scale  # beta' of eq. (6), see ERLConfig.boredom_scale
    traj_index = np.arange(L)[:, None] * c + np.arange(c + 1)[None, :]  # [L, c+1]: skill k's steps
    D = cfg.num_directions
    uniform_tables = np.full((env.n_states, D), 1.0 / D), np.full((env.n_states, D, 4), 0.25)

    coverage = CoverageTracker(env)
    snap_at = snapshot_points(cfg.num_updates, cfg.num_snapshots)
    snapshots, history = [], []
    states = prior.reset(rng)
    first, elapsed = 1, 0.0
    checkpoint = Path(checkpoint) if checkpoint is not None else None
    if checkpoint is not None and checkpoint.is_file():  # resume where a killed run stopped
        ck = torch.load(checkpoint, weights_only=False)
        if ck["config"] != to_dict(cfg):
            raise ValueError(f"checkpoint {checkpoint} belongs to another config; delete it to start afresh")
        phi_net.load_state_dict(ck["phi"]), agent.load_state_dict(ck["agent"])
        opt_phi.load_state_dict(ck["opt_phi"]), opt_agent.load_state_dict(ck["opt_agent"])
        rng.bit_generator.state = ck["rng"]
        coverage.load_state_dict(ck["coverage"])
        states, snapshots, history = ck["states"], ck["snapshots"], ck["history"]
        first, elapsed = ck["update"] + 1, ck["wall_s"]
    start = time.perf_counter() - elapsed
    bar = tqdm(range(first, cfg.num_updates + 1), desc=f"ERL {env.name}", disable=not progress,
               initial=first - 1, total=cfg.num_updates)
    clock = PhaseClock(timings)
    for update in bar:
        clock()
        # --- prior: reset to s0 with probability p_reset (Algorithm 1, line 5), then mu or skills (lines 6-7)
        starts = prior.next_batch(states, rng)
        is_rw = rng.random(N) < cfg.p_rw

        # --- collect (Algorithm 1, lines 4-14): the policies at every input, then a numpy time loop
        if is_rw.all():  # only random walks this batch (always when p_rw = 1): mu needs no policy
            probs_hi, probs_low = uniform_tables
        else:
            probs_hi, probs_low = agent.policy_tables()  # [n, |Omega|], [n, |Omega|, 4]
        clock("tables")
        batch = collect(env.transitions, starts, is_rw, probs_hi, probs_low, c, L, rng)
        clock("collect")
        states = batch.states[:, -1]
        coverage.add(batch.states)
        skills = torch.as_tensor(~is_rw)
        s_all = torch.as_tensor(batch.states)
        s_sk, d_sk, a_sk = s_all[skills], torch.as_tensor(batch.dirs)[skills], torch.as_tensor(batch.actions)[skills]

        # --- intrinsic rewards, eq. (2) and eq. (3), from the current phi
        phi = phi_net.table()  # [n, d], with grad for the representation step below
        phi_d = phi.detach()
        r_low = low_level_rewards(phi_d[s_sk[:, :-1]], phi_d[s_sk[:, 1:]],
                                  omega[d_sk.repeat_interleave(c, 1)])  # [B_s, K]
        r_hi = cfg.hi_reward_scale * high_level_rewards(phi_d[s_sk[:, 0]], phi_d[s_sk[:, -1]], L)  # [B_s, L]

        # --- A2C with Monte-Carlo returns (Algorithm 1, line 15)
        info = dict(entropy_hi=float("nan"), entropy_low=float("nan"))
        if len(s_sk):
            loss_agent, info = agent.loss(s_sk, d_sk, a_sk, r_low, r_hi, cfg.entropy_hi,
                                          cfg.entropy_low, cfg.value_coef)
            check_finite(loss_agent, "A2C", update)
            opt_agent.zero_grad(set_to_none=True)
            loss_agent.backward()
            opt_agent.step()
        clock("a2c")

        # --- representation, eq. (6) on D_mu and D_s (Algorithm 1, line 16)
        rw = s_all[torch.as_tensor(is_rw)]  # [B_rw, K+1]: L consecutive random walks of c steps
        phi_traj = phi[s_sk[:, traj_index].reshape(-1, c + 1)]  # [B_s * L, c+1, d]
        loss_bored = boredom_loss(phi_traj, cfg.boredom_norm) if len(s_sk) else torch.zeros(())
        if len(rw):
            u, v = rw[:, :-1].reshape(-1), rw[:, 1:].reshape(-1)
            y = u[torch.as_tensor(rng.permutation(len(u)))]  # (x, y) independent draws from D_mu
            loss_rep = representation_loss(phi[u], phi[v], phi[u], phi[y], phi_traj, cfg.beta,
                                           boredom_weight, cfg.boredom_norm)
        else:
            loss_rep = boredom_weight * loss_bored
        check_finite(loss_rep, "representation", update)
        opt_phi.zero_grad(set_to_none=True)
        loss_rep.backward()
        opt_phi.step()
        clock("representation")

        # --- logging and snapshots
        last = update == cfg.num_updates
        if update % cfg.log_every == 0 or last or update in snap_at:
            with torch.no_grad():
                embedding = phi_net.table().numpy().astype(np.float32)
            if update in snap_at:
                snapshots.append(embedding)
            if update % cfg.log_every == 0 or last:
                row = dict(update=update, env_steps=update * N * L * c,
                           dynamics_rank=dynamics_rank(embedding, env), reach=reach(batch.states, env),
                           coverage=coverage.coverage, loss_rep=loss_rep.item(),
                           loss_boredom=loss_bored.item(), entropy_hi=info["entropy_hi"],
                           entropy_low=info["entropy_low"], wall_s=time.perf_counter() - start)
                if update % cfg.log_every == 0:
                    history.append(row)
                bar.set_postfix(rank=f"{row['dynamics_rank']:.2f}", reach=row["reach"],
                                cov=f"{row['coverage']:.2f}", refresh=False)
        if checkpoint is not None and update % checkpoint_every == 0 and not last:
            save_checkpoint(checkpoint, dict(
                config=to_dict(cfg), update=update, wall_s=time.perf_counter() - start,
                phi=phi_net.state_dict(), agent=agent.state_dict(), opt_phi=opt_phi.state_dict(),
                opt_agent=opt_agent.state_dict(), rng=rng.bit_generator.state,
                coverage=coverage.state_dict(), states=states.copy(),
                snapshots=list(snapshots), history=list(history)))
        clock("logging")
    bar.close()
    if checkpoint is not None and checkpoint.is_file():
        checkpoint.unlink()

    # --- result
    wall = time.perf_counter() - start
    metrics = dict(row, wall_s=wall, pairwise_rank=pairwise_rank(embedding, env),
                   ms_per_update=1000.0 * wall / cfg.num_updates)
    return dict(embedding=embedding, snapshot_updates=snap_at.astype(np.int64),
                snapshots=np.stack(snapshots).astype(np.float32), history=history, metrics=metrics)
