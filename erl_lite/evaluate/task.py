"""The goal-reaching task of Section 4.1.2 and the A2C-MC trainer of its agents (Appendix B.1.2).

The task: one goal state per maze, reward ``r_t = 1`` on the step that enters
it and 0 otherwise, the episode ends at the goal or after 100 steps. An agent
is trained by vanilla A2C with Monte-Carlo returns (no bootstrapping),
``gamma = 0.98``, batches of 80 episodes, entropy bonus 0.01 and Adam at 1e-3.

All 80 episodes of a batch step together. The policy does not change while a
batch is collected, so one forward pass over every state gives the action
probabilities ``pi(. | s)`` of the whole maze; a step of the batch is then one
inverse-CDF lookup and one index into ``env.transitions`` for all episodes.
The loss of the batch is computed from the same per-state tables, indexed by
the visited states (the same loss as one forward pass per visited step).

An agent is any ``nn.Module`` with ``tables() -> (logits [n_states, 4],
values [n_states])``: :class:`erl_lite.evaluate.lfa.LinearCriticAgent` (Figure 4)
and :class:`erl_lite.evaluate.control.DeepAgent` (Figure 5).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..agent import mc_returns, softmax
from ..config import (EVAL_BUDGET_BATCHES, check_choice, check_non_negative, check_positive_int, get_budget,
                      replace)
from ..envs.gridworld import GridWorld
from ..networks import one_torch_thread

# One goal per maze, (row, col) in the map: the state furthest from s0 along the corridors, where the
# paper's figures put the end of each maze (Figure 2): the top-left end of the U-maze (89 steps from
# s0), the far (right) end of the T-maze's top bar (41 steps) and the far corner of the fourth room
# of 4-rooms (56 steps).
GOALS = {"umaze": (1, 1), "tmaze": (1, 41), "fourrooms": (25, 21)}


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run: an actor-critic on a frozen representation, Appendix B.1.2."""

    agent: str = "lfa"
    """lfa (linear critic on phi, one-hot actor; Figure 4) or control (MLP on phi; Figure 5)"""
    env: str = "umaze"
    """maze name, or the path of an ASCII layout file"""
    goal: tuple = (-1, -1)
    """(row, col) of the goal; (-1, -1): the map's 'G', else GOALS[env], else the state furthest from s0"""
    representation: str = "onehot"
    """the frozen representation: a run-store id (e.g. erl-<hash>), or a name for one given directly"""
    normalize: str = "standardize"
    """standardize (each feature zero mean, unit variance over the states) or none"""
    # Departure: the goals are 41-89 steps from s0 and an episode has 100 steps; from s0 a uniformly
    # random policy enters the goal with probability ~1e-7 (U-maze) to ~1e-2 (T-maze) per episode
    # (the chapter computes it exactly), so from s0 the reward is (almost) never seen and every curve
    # stays at 0. Episodes start at a uniformly random non-goal state instead.
    start: str = "uniform"
    """start of each episode: uniform (a uniformly random non-goal state) or s0"""
    episode_length: int = 100
    """steps per episode (paper: 100)"""
    num_episodes: int = 80
    """episodes per batch, i.e. per update (paper: 80)"""
    num_batches: int = 300
    """training batches (updates)"""
    gamma: float = 0.98
    """discount of the Monte-Carlo returns (paper: 0.98)"""
    entropy_coef: float = 0.01
    """entropy bonus of the actor (paper: 0.01)"""
    value_coef: float = 0.5
    """weight of the critic's squared error in the A2C loss (not given in the paper)"""
    lr: float = 1e-3
    """Adam learning rate (paper: 1e-3)"""
    hidden: int = 64
    """width of the two tanh hidden layers of the actor (lfa) or of the trunk (control) (paper: 64)"""
    seed: int = 0
    """seed of the agent's weights and of every episode"""

    def __post_init__(self):
        check_choice(self, "agent", ("lfa", "control"))
        check_choice(self, "normalize", ("standardize", "none"))
        check_choice(self, "start", ("uniform", "s0"))
        for name in ("episode_length", "num_episodes", "num_batches", "hidden"):
            check_positive_int(self, name)
        for name in ("entropy_coef", "value_coef", "lr"):
            check_non_negative(self, name)
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        if len(self.goal) != 2:
            raise ValueError(f"goal must be (row, col), got {self.goal!r}")
        object.__setattr__(self, "goal", tuple(int(v) for v in self.goal))


def eval_preset(agent: str = "lfa", env: str = "umaze", budget: str | None = None, **overrides) -> EvalConfig:
    """The evaluation config of ``agent`` on ``env`` at ``budget`` (batches: config.EVAL_BUDGET_BATCHES), then
    ``overrides``."""
    budget = get_budget(budget)
    return replace(EvalConfig(agent=agent, env=env, num_batches=EVAL_BUDGET_BATCHES[budget]), **overrides)


def goal_state(env: GridWorld, goal: tuple = (-1, -1)) -> int:
    """The goal state: the cell ``goal`` (row, col) if given, else the map's ``G``, else GOALS, else the furthest state.

    Raises ValueError when the cell is a wall or off the map.
    """
    goal = tuple(goal)
    if goal == (-1, -1):
        if env.goal is not None:
            return env.goal
        if env.name in GOALS:
            goal = GOALS[env.name]
        else:
            return int(env.distances(env.start).argmax())
    r, c = goal
    if not (0 <= r < env.shape[0] and 0 <= c < env.shape[1]) or env.index[r, c] < 0:
        raise ValueError(f"goal (row {r}, col {c}) is not a free cell of {env.name}")
    return int(env.index[r, c])


def start_states(env: GridWorld, goal: int, start: str, num: int, rng: np.random.Generator) -> np.ndarray:
    """[num] start states: s0, or uniform over the states other than the goal."""
    if start == "s0":
        return np.full(num, env.start, dtype=np.int64)
    s = rng.integers(0, env.n_states - 1, size=num)
    return s + (s >= goal)  # skip the goal


def run_episodes_batched(transitions: np.ndarray, terminal: np.ndarray, probs: np.ndarray,
                         starts: np.ndarray, uniforms: np.ndarray) -> dict:
    """Run A x B episodes of T steps together, agent a under its own fixed policy table.

    The one episode stepper of the gridworld agents (:func:`run_episodes` is its goal-task view):
    the action is the inverse CDF of ``pi_a(. | s_t)`` at ``uniforms[t, a, b]``; an episode ends on
    entering a terminal state and stays there, ``alive`` False. The A agents' mazes are laid side
    by side as one table of ``A * n_states`` states (agent a's state s is ``a * n_states + s``, its
    terminal states absorbing), so a step of every episode is one gather of the CDF rows, one
    comparison and one gather of the next states; arrays are time-major, so each step writes
    contiguous rows.

    Args:
        transitions: [n_states, 4] next state per (state, action).
        terminal: [n_states] bool, the states that end an episode (the goal region).
        probs: [A, n_states, 4] action probabilities of each agent.
        starts: [A, B] start states.
        uniforms: [T, A, B] draws in [0, 1).
    Returns:
        dict of numpy arrays: ``states`` [T+1, A, B], ``actions`` [T, A, B], ``alive`` [T, A, B]
        (step t is part of the episode: s_t is not terminal), ``success`` [A, B] (the episode ended
        in a terminal state).
    """
    T, A, B = uniforms.shape
    n = transitions.shape[0]
    offset = np.arange(A)[:, None] * n  # [A, 1]
    nxt = np.where(terminal[:, None], np.arange(n)[:, None], transitions)  # terminal states absorb
    nxt = (nxt[None] + offset[..., None]).reshape(-1)  # [A * n * 4]: index (a * n + s) * 4 + action
    cdf = np.cumsum(probs, axis=-1).reshape(-1, 4)  # [A * n, 4]
    c0, c1, c2 = (np.ascontiguousarray(cdf[:, k]) for k in range(3))  # the last action takes the rest
    ends = np.tile(terminal, A)  # [A * n]
    states = np.empty((T + 1, A * B), dtype=np.int64)
    actions = np.empty((T, A * B), dtype=np.int64)
    states[0] = (np.asarray(starts) + offset).reshape(-1)
    u = uniforms.reshape(T, A * B)
    last = T
    for t in range(T):
        s = states[t]
        if t % 8 == 0 and ends[s].all():  # every episode has ended: the rest stays put
            states[t + 1:] = s
            actions[t:] = 0
            last = t
            break
        a, ut = actions[t], u[t]
        np.greater_equal(ut, c0[s], out=a, casting="unsafe")
        a += ut >= c1[s]
        a += ut >= c2[s]
        np.take(nxt, s * 4 + a, out=states[t + 1])
    alive = ~ends[states[:-1]]
    if last < T:
        alive[last:] = False
    states = states.reshape(T + 1, A, B)
    states -= offset[None]  # back to each agent's own state indices
    return dict(states=states, actions=actions.reshape(T, A, B), alive=alive.reshape(T, A, B),
                success=terminal[states[-1]])


def run_episodes(transitions: np.ndarray, goal: int, probs: np.ndarray, starts: np.ndarray,
                 uniforms: np.ndarray) -> dict:
    """Run B episodes of T steps together under a fixed policy table (or A agents' B episodes each).

    The action at step t of episode b is the inverse CDF of ``pi(. | s_t)`` at
    ``uniforms[b, t]``: the number of cumulative probabilities ``<= u``. An
    episode ends when it enters the goal; after that it stays there, with
    reward 0, action 0 and ``alive`` False. With a leading agent axis (``probs`` [A, n_states, 4],
    ``starts`` [A, B], ``uniforms`` [A, B, T]) agent a's episodes follow ``probs[a]``: the
    A x B episodes step together, and each is the episode it would be alone (integer
    lookups and comparisons only, so bit for bit). The steps are :func:`run_episodes_batched`'s,
    with the goal as the one terminal state; this is its episode-major view with rewards.

    Args:
        transitions: [n_states, 4] next state per (state, action).
        goal: the goal state.
        probs: [n_states, 4] (or [A, n_states, 4]) action probabilities at every state.
        starts: [B] (or [A, B]) start states (not the goal).
        uniforms: [B, T] (or [A, B, T]) draws in [0, 1).
    Returns:
        dict of numpy arrays: ``states`` [B, T+1], ``actions`` [B, T], ``rewards``
        [B, T] float (1.0 on the step that enters the goal), ``alive`` [B, T]
        bool (the step is part of the episode); each with the leading [A] if given one.
    """
    stacked = np.ndim(probs) == 3
    if not stacked:
        probs, starts, uniforms = probs[None], np.asarray(starts)[None], uniforms[None]
    terminal = np.arange(len(transitions)) == goal
    out = run_episodes_batched(transitions, terminal, probs, starts, np.moveaxis(uniforms, -1, 0))
    # episode-major and C-contiguous, as the loss's sums expect (their order follows the memory layout)
    states, actions, alive = (np.ascontiguousarray(np.moveaxis(out[k], 0, -1)) for k in ("states", "actions", "alive"))
    actions[~alive] = 0
    rewards = (alive & (states[..., 1:] == goal)).astype(np.float64)
    out = dict(states=states, actions=actions, rewards=rewards, alive=alive)
    return out if stacked else {k: v[0] for k, v in out.items()}


def a2c_loss(logits: torch.Tensor, values: torch.Tensor, batch: dict, gamma: float,
             entropy_coef: float, value_coef: float) -> tuple[torch.Tensor, dict]:
    """A2C loss with Monte-Carlo returns on a batch of episodes, from per-state tables.

    ``loss = -mean(log pi(a_t|s_t) (G_t - V(s_t))) + value_coef mean((G_t - V(s_t))^2)
    - entropy_coef mean(H(pi(.|s_t)))``, the means over the steps of the episodes
    (``alive``), the advantage detached, ``G_t = sum_{j>=t} gamma^(j-t) r_j``.

    Args:
        logits: [n_states, 4] actor logits at every state (or [A, n_states, 4]: A agents).
        values: [n_states] critic at every state (or [A, n_states]).
        batch: the dict of :func:`run_episodes` (with the leading [A] for A agents).
    Returns:
        (scalar loss, or [A] losses, one per agent; dict of floats, or of [A] numpy arrays:
        policy_loss, value_loss, entropy).
    """
    stacked = logits.dim() == 3
    if not stacked:
        logits, values, batch = logits[None], values[None], {k: v[None] for k, v in batch.items()}
    agent = torch.arange(logits.shape[0])[:, None, None]  # [A, 1, 1]
    s = torch.as_tensor(batch["states"][:, :, :-1])  # [A, B, T]
    a = torch.as_tensor(batch["actions"])
    mask = torch.as_tensor(batch["alive"], dtype=torch.float32)
    returns = mc_returns(torch.as_tensor(batch["rewards"], dtype=torch.float32), gamma)
    logp_all = torch.log_softmax(logits, -1)  # [A, n, 4]
    entropy_all = -(logp_all.exp() * logp_all).sum(-1)  # [A, n]
    n = mask.sum((1, 2)).clamp(min=1.0)  # [A]
    v = values[agent, s]  # [A, B, T]
    logp = logp_all[agent, s, a]
    advantage = (returns - v).detach()
    policy_loss = -(logp * advantage * mask).sum((1, 2)) / n
    value_loss = (((returns - v) ** 2) * mask).sum((1, 2)) / n
    entropy = (entropy_all[agent, s] * mask).sum((1, 2)) / n
    loss = policy_loss + value_coef * value_loss - entropy_coef * entropy
    info = dict(policy_loss=policy_loss, value_loss=value_loss, entropy=entropy)
    if not stacked:
        return loss[0], {k: x.item() for k, x in info.items()}
    return loss, {k: x.detach().numpy().copy() for k, x in info.items()}


def episode_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """Discounted return from the start of each episode, ``G_0 = sum_t gamma^t r_t``: rewards [..., T] -> [...]."""
    return rewards @ (gamma ** np.arange(rewards.shape[-1]))


class AgentBatch(nn.Module):
    """A agents as one module: their tables stacked on a leading agent axis.

    Each agent computes its own tables with its own weights (so each is what it would be alone,
    bit for bit); one Adam over the batch's parameters is A independent Adams (Adam is
    elementwise). The agents are trained in place.

    Args:
        agents: A modules with ``tables() -> (logits [n_states, 4], values [n_states])``.
    """

    def __init__(self, agents: list[nn.Module]):
        super().__init__()
        self.agents = nn.ModuleList(agents)

    def tables(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits [A, n_states, 4], values [A, n_states]) at every state, with grad."""
        logits, values = zip(*(agent.tables() for agent in self.agents))
        return torch.stack(logits), torch.stack(values)


def batch_key(cfg: EvalConfig) -> EvalConfig:
    """What agents trained together must share: ``cfg`` but for its seed and representation."""
    return replace(cfg, seed=0, representation="")


@one_torch_thread
def train_agents(agents: list[torch.nn.Module], env: GridWorld, cfgs: list[EvalConfig],
                 progress: bool = False) -> list[dict]:
    """Train A agents on the goal task by A2C-MC together; their learning curves, one point per batch.

    Agent a is ``agents[a]`` on ``cfgs[a]``; the configs differ at most in their seed and
    representation (:func:`batch_key`). Each batch collects the 80 episodes of every agent in one
    loop over time (:func:`run_episodes`), computes every agent's loss from its own tables
    (:func:`a2c_loss`) and takes one Adam step for all (:class:`AgentBatch`); the agents are trained in place.
    Agent a draws its episodes' random numbers from ``np.random.default_rng(cfgs[a].seed)`` alone,
    in the order one agent trained alone draws them, so its curve does not depend on its
    batch-mates (the tests check it).

    Returns:
        one dict per agent (see :func:`train_agent`).
    """
    from tqdm.auto import tqdm

    if len({batch_key(c) for c in cfgs}) != 1:
        raise ValueError("agents trained together must share their config but for seed and representation")
    cfg, A = cfgs[0], len(agents)
    goal = goal_state(env, cfg.goal)
    rngs = [np.random.default_rng(c.seed) for c in cfgs]
    net = AgentBatch(agents)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    keys = ("return", "success", "steps", "value_loss", "entropy")
    curve = {k: np.zeros((A, cfg.num_batches)) for k in keys}
    t0 = time.perf_counter()
    for i in tqdm(range(cfg.num_batches), disable=not progress, desc=f"{A} x {cfg.agent} {env.name}"):
        # --- collect 80 episodes of every agent with its current policy, all at once
        with torch.no_grad():
            logits, _ = net.tables()
        probs = softmax(logits.numpy())  # [A, n, 4]
        starts = np.stack([start_states(env, goal, cfg.start, cfg.num_episodes, r) for r in rngs])
        uniforms = np.stack([r.random((cfg.num_episodes, cfg.episode_length)) for r in rngs])
        batch = run_episodes(env.transitions, goal, probs, starts, uniforms)  # [A, B, ...]
        # --- every agent's A2C loss and one Adam step for all
        logits, values = net.tables()
        loss, info = a2c_loss(logits, values, batch, cfg.gamma, cfg.entropy_coef, cfg.value_coef)
        opt.zero_grad()
        loss.sum().backward()
        opt.step()
        # --- log
        curve["return"][:, i] = episode_returns(batch["rewards"], cfg.gamma).mean(-1)
        curve["success"][:, i] = batch["rewards"].sum(-1).mean(-1)
        curve["steps"][:, i] = batch["alive"].sum(-1).mean(-1)
        curve["value_loss"][:, i], curve["entropy"][:, i] = info["value_loss"], info["entropy"]
    with torch.no_grad():
        _, values = net.tables()
    wall = time.perf_counter() - t0
    episodes = (np.arange(cfg.num_batches) + 1) * cfg.num_episodes
    return [dict({k: curve[k][a] for k in keys}, episodes=episodes, values=values[a].numpy().astype(np.float64),
                 wall_s=wall / A) for a in range(A)]


def train_agent(agent: torch.nn.Module, env: GridWorld, cfg: EvalConfig, progress: bool = False) -> dict:
    """Train ``agent`` on the goal task of ``cfg`` by A2C-MC; the learning curve, one point per batch.

    Seeds once: the agent's weights were drawn by its constructor; the episodes
    use ``np.random.default_rng(cfg.seed)``. The same computation as one agent of
    :func:`train_agents`.

    Returns:
        dict of numpy arrays [num_batches]: ``episodes`` (episodes trained on
        after the batch), ``return`` (mean discounted return G_0 of the batch's
        episodes), ``success`` (fraction that reached the goal, the undiscounted
        return), ``steps`` (mean episode length), ``value_loss``, ``entropy``;
        and ``values`` [n_states], the critic at the end, and ``wall_s`` (of
        a batch of A agents: its wall time over A).
    """
    return train_agents([agent], env, [cfg], progress)[0]


def optimal_return(env: GridWorld, goal: int, start: str = "uniform", gamma: float = 0.98) -> float:
    """E[V*(s_0)] over the start distribution: the ceiling of the ``return`` curve (value iteration).

    Every goal of :data:`GOALS` is fewer than 100 steps from every state, so the
    100-step limit does not lower it.
    """
    from ..metrics import value_iteration

    values = value_iteration(env, goal, gamma)
    if start == "s0":
        return float(values[env.start])
    return float(np.delete(values, goal).mean())
