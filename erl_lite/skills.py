"""Directional skills and the covering policy on a FIXED representation (chapters 3 and 4).

Algorithm 1 trains phi, pi_low and pi_hi together. To look at the policies on
their own, :func:`train_skills` freezes phi (a table [n_states, d], e.g. the
exact Laplacian eigenvectors of :func:`erl_lite.metrics.laplacian_eigenvectors`
or a stored ERL embedding) and trains the package's
:class:`~erl_lite.agent.HierarchicalAgent` with the same pieces as
:func:`erl_lite.erl.train`: the batched collector :func:`erl_lite.erl.collect`,
the rewards eq. (2) and eq. (3), and the A2C-MC loss.

* ``train_hi=False`` (chapter 3): every skill's direction is drawn uniformly
  from Omega, so each of the |Omega| skills gets the same share of data and
  only pi_low learns (its loss; pi_hi is never used for acting).
* ``train_hi=True`` (chapter 4): pi_hi chooses the directions and is trained
  on eq. (3).

:func:`rollout` runs a trained skill from a given state, for drawing.

    import erl_lite as erl
    from erl_lite.skills import train_skills, rollout
    env = erl.GridWorld.from_name("umaze")
    _, phi = erl.laplacian_eigenvectors(env, 2)
    out = train_skills(env, phi, num_updates=300)
    rollout(out["agent"], env, env.start, direction=0, num_steps=30)
"""
from __future__ import annotations

import time

import numpy as np
import torch

from .agent import HierarchicalAgent, high_level_rewards, low_level_rewards
from .config import SKILL_UPDATES, get_budget
from .envs.gridworld import GridWorld
from .envs.priors import make_prior
from .networks import one_torch_thread


def skill_updates(budget: str | None = None) -> int:
    """Updates of :func:`train_skills` for ``budget`` (default ``$ERL_BUDGET``), from config.SKILL_UPDATES."""
    return SKILL_UPDATES[get_budget(budget)]


@one_torch_thread
def train_skills(env: GridWorld, phi: np.ndarray, skill_length: int = 30, num_skills: int = 1,
                 num_walkers: int = 32, num_updates: int = 600, train_hi: bool = False,
                 prior: str = "uniform", p_reset: float = 0.3, hi_reward_scale: float = 1.0,
                 entropy_hi: float = 0.3, entropy_low: float = 0.1, value_coef: float = 0.5,
                 lr: float = 1e-3, num_directions: int = 8, hidden: int = 128, seed: int = 0,
                 log_every: int = 10) -> dict:
    """Train (pi_hi, pi_low) by A2C-MC on a fixed representation ``phi``.

    Args:
        env: the maze.
        phi: [n_states, d] fixed representation (never trained here).
        skill_length, num_skills: c and L.
        num_walkers: N, high-level trajectories per update (all of them run skills).
        train_hi: False: directions uniform over Omega and only pi_low's use matters;
            True: pi_hi picks them and is trained on eq. (3).
        prior: start states of each batch, ``"uniform"`` or ``"nonuniform"`` (s0 with
            probability ``p_reset``, else where the walker stopped).
        hi_reward_scale: factor on eq. (3) (as :attr:`erl_lite.ERLConfig.hi_reward_scale`).
        entropy_hi, entropy_low, value_coef, lr: as in Appendix B.1 (RMSprop).
    Returns:
        dict with ``agent`` (the trained :class:`HierarchicalAgent`), ``history``
        (rows every ``log_every`` updates: update, mean eq. (2) reward per direction
        ``r_low_by_dir`` [|Omega|], mean ``r_hi``, ``entropy_hi``, ``entropy_low``,
        ``reach``) and ``wall_s``.
    """
    from .erl import collect  # the collector of Algorithm 1

    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    phi_t = torch.as_tensor(np.asarray(phi), dtype=torch.float32)
    if phi_t.shape[0] != env.n_states:
        raise ValueError(f"phi must be [n_states={env.n_states}, d], got {tuple(phi_t.shape)}")
    c, L, N, D = skill_length, num_skills, num_walkers, num_directions
    agent = HierarchicalAgent(env.n_states, c, L, D, hidden, generator=gen, dim=phi_t.shape[1])
    opt = torch.optim.RMSprop(agent.parameters(), lr=lr)
    start_prior = make_prior(prior, env, N, p_reset)
    states = start_prior.reset(rng)
    omega = agent.omega
    dist0 = env.distances(env.start)
    history, start = [], time.perf_counter()
    uniform_hi = np.full((env.n_states, D), 1.0 / D)
    for update in range(1, num_updates + 1):
        starts = start_prior.next_batch(states, rng)
        probs_hi, probs_low = agent.policy_tables()
        if not train_hi:
            probs_hi = uniform_hi
        batch = collect(env.transitions, starts, np.zeros(N, bool), probs_hi, probs_low, c, L, rng)
        states = batch.states[:, -1]
        s = torch.as_tensor(batch.states)
        d = torch.as_tensor(batch.dirs)
        a = torch.as_tensor(batch.actions)
        dirs_t = d.repeat_interleave(c, 1)
        r_low = low_level_rewards(phi_t[s[:, :-1]], phi_t[s[:, 1:]], omega[dirs_t])  # eq. (2), [N, L*c]
        r_hi = hi_reward_scale * high_level_rewards(phi_t[s[:, 0]], phi_t[s[:, -1]], L)  # eq. (3), [N, L]
        loss, info = agent.loss(s, d, a, r_low, r_hi, entropy_hi if train_hi else 0.0, entropy_low,
                                value_coef)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if update % log_every == 0 or update == num_updates:
            by_dir = torch.zeros(D).index_add_(0, dirs_t.reshape(-1), r_low.reshape(-1))
            count = torch.bincount(dirs_t.reshape(-1), minlength=D).clamp(min=1)
            from_s0 = batch.states[:, 0] == env.start
            history.append(dict(update=update, r_low_by_dir=(by_dir / count).tolist(),
                                r_low=float(r_low.mean()), r_hi=float(r_hi[:, 0].mean()),
                                entropy_hi=info["entropy_hi"], entropy_low=info["entropy_low"],
                                reach=int(dist0[batch.states[from_s0]].max()) if from_s0.any() else 0))
    return dict(agent=agent, history=history, wall_s=time.perf_counter() - start)


def rollout(agent: HierarchicalAgent, env: GridWorld, start: int, direction: int | None = None,
            num_steps: int | None = None, num_rollouts: int = 1, seed: int = 0) -> np.ndarray:
    """Trajectories [num_rollouts, num_steps + 1] of skill ``direction`` from ``start``.

    With ``direction=None`` pi_hi picks a direction every c steps (the covering
    policy); ``num_steps`` defaults to one skill (c) with a direction, L*c without.
    Actions are sampled from the policies, as during training.
    """
    from .erl import collect

    rng = np.random.default_rng(seed)
    c = agent.c
    probs_hi, probs_low = agent.policy_tables()
    if direction is not None:
        probs_hi = np.zeros_like(probs_hi)
        probs_hi[:, direction] = 1.0
    num_steps = (c if direction is not None else agent.L * c) if num_steps is None else num_steps
    num_skills = -(-num_steps // c)
    starts = np.full(num_rollouts, start, dtype=np.int64)
    batch = collect(env.transitions, starts, np.zeros(num_rollouts, bool), probs_hi, probs_low, c,
                    num_skills, rng)
    return batch.states[:, :num_steps + 1]
