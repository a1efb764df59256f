"""Reward shaping with a frozen representation on the gridworlds (Section 4.2.1, Figure 7).

The task: from s0, reach the goal at the far end of the maze (``task.GOALS``:
the end of the U, of the T's right bar, the far corner of the fourth room),
with one of the rewards of :mod:`erl_lite.envs.rewards`: sparse, dense
``-||phi(s') - phi(g)||`` or mix, with phi = ours (ERL, non-uniform prior),
Lap-rep (non-uniform, and uniform as the privileged reference) or the raw
position (the "L2" reward). The episode ends at the goal or after
``episode_length`` steps.

The agent does not see phi, which is only in the reward: every variant trains
the same actor-critic on the same input, the one-hot code of the state (as
every network of the paper's gridworlds), so the reward is the only
difference. It is the control agent of Figure 5
(:class:`erl_lite.evaluate.control.DeepAgent`: two 64-unit tanh layers, a
softmax head over the 4 moves and a linear critic) with phi = the one-hot code,
trained by A2C with Monte-Carlo returns with Appendix B.1.2's settings (gamma
0.98, 80 episodes per update, entropy 0.01) but for the learning rate
(:class:`ShapingConfig` says why). Every agent makes the same number of updates
(``num_batches``); an agent that reaches the goal sooner spends fewer
environment steps on them, so the curves, drawn against environment steps,
end at different steps.

Every (variant, seed) agent of a maze is trained in one batched computation:
the A agents' weights are stacked ([A, ...] tensors, :class:`StackedDeepAgents`),
their A x 80 episodes step together through ``env.transitions``
(:func:`run_episodes_batched`, a loop over time only), the loss of each is
computed from per-(state, action) sums of the batch (:func:`episode_statistics`,
:func:`a2c_losses`), and one Adam step updates all of them (Adam is
elementwise, so this is A independent Adams). Agent seed k draws its initial
weights and its episodes' random numbers from seed k alone, whatever variant it
trains and whoever its batch-mates are (the tests check it), so the variants of
a seed are compared on the same draws, as in Figure 5.

Representations come from the run store through exactly the specs of the
evaluation chapter (:data:`erl_lite.evaluate.protocol.REPRESENTATIONS`), so a
book build trains none of them twice; the curves are stored too (kind
``shaping``), keyed by a :class:`ShapingConfig` that names the representation
runs by id.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .. import config as C
from ..agent import softmax
from ..envs.gridworld import GridWorld
from ..envs.gym_env import GridWorldEnv
from ..envs.rewards import GoalReward, mean_scale
from ..experiments import get_runs, run_id, run_parallel, spec
from ..networks import one_torch_thread, tanh
from ..runs import RunStore, write_json
from .control import DeepAgent
from .protocol import ENVS, REPRESENTATIONS, compare
from .task import goal_state, run_episodes_batched

# variant -> (where phi comes from, reward kind). Sources: a key of protocol.REPRESENTATIONS (a
# stored run), "position" (the cell's (row, col): the L2 reward), "bfs" (phi(s) = BFS distance to
# the goal, so the dense reward is minus the true distance: an oracle, not in the paper), None.
VARIANTS = {
    "erl-dense": ("erl", "dense"),
    "erl-mix": ("erl", "mix"),
    "laprep-dense": ("laprep", "dense"),
    "laprep-mix": ("laprep", "mix"),
    "laprep-uniform-dense": ("laprep-uniform", "dense"),
    "laprep-uniform-mix": ("laprep-uniform", "mix"),
    "allo-dense": ("allo", "dense"),
    "allo-mix": ("allo", "mix"),
    "l2": ("position", "dense"),
    "l2-mix": ("position", "mix"),
    "sparse": (None, "sparse"),
    "oracle": ("bfs", "dense"),
}
# Figure 7's variants: dense and mix for ours and both Lap-reps, L2 and sparse; ALLO's dense and mix
# (non-uniform prior: the later Laplacian baseline, not in the paper); and the oracle, the reference of
# what this agent can do with a reward that knows the walls exactly.
FIGURE_VARIANTS = ("erl-dense", "erl-mix", "laprep-dense", "laprep-mix", "laprep-uniform-dense",
                   "laprep-uniform-mix", "allo-dense", "allo-mix", "l2", "sparse", "oracle")
LABELS = {
    "erl-dense": r"ours dense (non-uniform)",
    "erl-mix": r"ours mix (non-uniform)",
    "laprep-dense": r"Lap-rep dense (non-uniform)",
    "laprep-mix": r"Lap-rep mix (non-uniform)",
    "laprep-uniform-dense": r"Lap-rep dense (uniform)",
    "laprep-uniform-mix": r"Lap-rep mix (uniform)",
    "allo-dense": r"ALLO dense (non-uniform)",
    "allo-mix": r"ALLO mix (non-uniform)",
    "l2": "L2 (position) dense",
    "l2-mix": "L2 (position) mix",
    "sparse": "sparse",
    "oracle": "oracle: -BFS distance (not in the paper)",
}
CURVE_KEYS = ("steps", "success", "goal_return", "return", "length", "entropy")


@dataclass(frozen=True)
class ShapingConfig:
    """The reward-shaping agents of one maze: every variant and seed, trained together."""

    env: str = "umaze"
    """maze name (or an ASCII layout file)"""
    goal: tuple = (-1, -1)
    """(row, col) of the goal; (-1, -1): the map's 'G', else task.GOALS[env] (the far end)"""
    variants: tuple = FIGURE_VARIANTS
    """reward variants (keys of VARIANTS)"""
    seeds: tuple = (0, 1, 2, 3, 4)
    """agent seeds; seed k shapes with the representations of seed k (the paper: 5 runs)"""
    representation_ids: tuple = ()
    """((source, seed, run-store id), ...) of the representations used (filled in by get_shaping)"""
    eps: float = 0.0
    """success radius in cells: the episode ends and the sparse reward is 1 within eps of g (0: g itself)"""
    mix_weight: float = 0.5
    """weight of the dense reward in mix (Wu et al., 2019; the paper: 0.5)"""
    # Departure: the paper uses the raw distance and grid-searches SAC's reward scale per
    # representation; here one rule for all (scales differ ~100x between methods): see envs.rewards.
    scale: str = "mean"
    """dense reward divisor: mean (mean over states of ||phi(s) - phi(g)||) or none (1)"""
    # Adam moves the critic ~lr per update, so returns must be O(1), as the sparse task's are: at
    # 1 - gamma, a walker that stayed at a state of mean distance forever would return -1.
    reward_scale: float = 0.02
    """factor on the dense reward after the divisor (the paper grid-searches SAC's reward scale)"""
    # Three times the shortest path (shaping_preset: episode_length_for), measured on the oracle reward
    # at lr 1e-2, 5 seeds, 400 batches: at 2x the U-maze's agents reached the goal in 92-93% of their
    # final episodes (the time limit cut the slower ones), at 3x in 100% (T-maze 98-99% and 100%,
    # 4-rooms 99-100% and 100%); a random walk from s0 still (almost) never reaches the goal (the
    # shaping chapter computes it).
    episode_length: int = 200
    """T: steps per episode (the paper's gridworld tasks: 100; its SAC episodes: 1000)"""
    num_episodes: int = 80
    """episodes per batch, i.e. per update (Appendix B.1.2: 80)"""
    num_batches: int = 400
    """training batches (updates) per agent (the budget: config.SHAPING_BUDGET_BATCHES)"""
    gamma: float = 0.98
    """discount of the Monte-Carlo returns (Appendix B.1.2: 0.98)"""
    entropy_coef: float = 0.01
    """entropy bonus (Appendix B.1.2: 0.01)"""
    value_coef: float = 0.5
    """weight of the critic's squared error (not given in the paper; as evaluate.task)"""
    # Departure, measured on the oracle reward (-BFS distance to g, none of the compared rewards), 5 seeds,
    # 400 batches: at 1e-3 the agent reached the U-maze's and 4-rooms' goal in 0-59% and 0-92% of its
    # final episodes; at 3e-3 in 99-100%, but its success passed one half only after 130-230 batches;
    # at 1e-2 after 30-100, at 3e-2 after 15-80. We took 1e-2.
    lr: float = 1e-2
    """Adam learning rate (Appendix B.1.2: 1e-3)"""
    hidden: int = 64
    """width of the two tanh layers (Appendix B.1.2: 64)"""
    agent_input: str = "onehot"
    """what the agent sees: onehot (as every network of the paper's gridworlds) or position (the cell, scaled);
    never phi, which is only in the reward"""

    def __post_init__(self):
        C.check_choice(self, "scale", ("mean", "none"))
        C.check_choice(self, "agent_input", ("position", "onehot"))
        for name in ("episode_length", "num_episodes", "num_batches", "hidden"):
            C.check_positive_int(self, name)
        for name in ("eps", "entropy_coef", "value_coef", "lr", "reward_scale"):
            C.check_non_negative(self, name)
        if not 0.0 <= self.gamma <= 1.0 or not 0.0 <= self.mix_weight <= 1.0:
            raise ValueError(f"gamma and mix_weight must be in [0, 1], got {self.gamma}, {self.mix_weight}")
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown or not self.variants:
            raise ValueError(f"unknown variant(s) {unknown}; known: {', '.join(VARIANTS)}")
        if not self.seeds:
            raise ValueError("give at least one seed")
        object.__setattr__(self, "goal", tuple(int(v) for v in self.goal))
        object.__setattr__(self, "variants", tuple(self.variants))
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))
        object.__setattr__(self, "representation_ids", tuple(tuple(r) for r in self.representation_ids))


def episode_length_for(env: GridWorld, goal: int, factor: float = 3.0) -> int:
    """``factor`` times the shortest path from s0 to the goal, rounded up to a multiple of 10 steps."""
    return int(np.ceil(factor * env.distances(env.start)[goal] / 10.0)) * 10


def shaping_preset(env: str = "umaze", budget: str | None = None, **overrides) -> ShapingConfig:
    """The config of ``env`` at ``budget``, then ``overrides``: batches from config.SHAPING_BUDGET_BATCHES,
    seeds from config.EVAL_BUDGET_SEEDS (those of the evaluation chapter), episodes of
    :func:`episode_length_for` (of the default goal, or of ``overrides["goal"]``)."""
    budget = C.get_budget(budget)
    grid = GridWorld.load(env)
    goal = goal_state(grid, overrides.get("goal", (-1, -1)))
    base = ShapingConfig(env=env, num_batches=C.SHAPING_BUDGET_BATCHES[budget],
                         seeds=tuple(range(C.EVAL_BUDGET_SEEDS[budget])),
                         episode_length=episode_length_for(grid, goal))
    return C.replace(base, **overrides)


# --- the agents --------------------------------------------------------------------------------
def agent_features(env: GridWorld, kind: str = "onehot") -> np.ndarray:
    """What the agent sees of state s: [n_states, d] float32.

    ``onehot``: the one-hot code (d = n_states), as every network of the paper's gridworlds sees it;
    ``position``: the cell (row, col) scaled to [-1, 1] over the free cells on each axis (d = 2), as
    SAC sees the body's position in the paper's AntMaze.
    """
    if kind == "onehot":
        return np.eye(env.n_states, dtype=np.float32)
    if kind != "position":
        raise ValueError(f"agent input must be position or onehot, got {kind!r}")
    lo, hi = env.cells.min(0), env.cells.max(0)
    return (2.0 * (env.cells - lo) / np.maximum(hi - lo, 1) - 1.0).astype(np.float32)


class StackedDeepAgents(nn.Module):
    """A actor-critics ``x(s) -> 64 tanh -> 64 tanh -> (4 logits, V)`` with their weights stacked.

    The :class:`~erl_lite.evaluate.control.DeepAgent` of Figure 5, A of them evaluated as one
    batched computation (the tests check each equals its DeepAgent): every weight is one
    ``[A, ...]`` tensor, so one Adam over these tensors is A independent Adams (it is elementwise).

    Args:
        agents: A DeepAgents on the same features, whose weights are copied.
    """

    def __init__(self, agents: list[DeepAgent]):
        super().__init__()

        def stack(fn):
            return nn.Parameter(torch.stack([fn(a).detach().clone() for a in agents]))

        self.register_buffer("features", agents[0].features.clone())  # [n, d], shared
        n, d = self.features.shape
        # on the one-hot code the first layer's output is its weight: a row lookup, not an n x n product
        self.one_hot = n == d and bool(torch.equal(self.features, torch.eye(n)))
        self.w1 = stack(lambda a: a.trunk[0].weight.t())  # [A, d, H]
        self.b1 = stack(lambda a: a.trunk[0].bias[None])  # [A, 1, H]
        self.w2 = stack(lambda a: a.trunk[2].weight.t())  # [A, H, H]
        self.b2 = stack(lambda a: a.trunk[2].bias[None])
        self.wp = stack(lambda a: a.policy_head.weight.t())  # [A, H, 4]
        self.bp = stack(lambda a: a.policy_head.bias[None])  # [A, 1, 4]
        self.wv = stack(lambda a: a.value_head.weight.t())  # [A, H, 1]
        self.bv = stack(lambda a: a.value_head.bias[None])  # [A, 1, 1]

    @classmethod
    def from_seeds(cls, features: np.ndarray, seeds, hidden: int = 64) -> "StackedDeepAgents":
        """One agent per entry of ``seeds``: ``DeepAgent(features, hidden, Generator().manual_seed(seed))``."""
        return cls([DeepAgent(features, hidden, torch.Generator().manual_seed(int(s))) for s in seeds])

    def tables(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits [A, n_states, 4], values [A, n_states]) at every state, with grad."""
        h = tanh((self.w1 if self.one_hot else torch.matmul(self.features, self.w1)) + self.b1)  # [A, n, H]
        h = tanh(torch.baddbmm(self.b2, h, self.w2))
        return torch.baddbmm(self.bp, h, self.wp), torch.baddbmm(self.bv, h, self.wv)[..., 0]


# --- episodes ---------------------------------------------------------------------------------
def episode_statistics(states: np.ndarray, actions: np.ndarray, alive: np.ndarray, rewards: np.ndarray,
                       gamma: float, n_states: int) -> dict:
    """What the A2C-MC loss needs from a batch, summed per (agent, state, action): the loss of every
    step is a function of its state, action and return only, so its sum over steps is one of these
    sums (:func:`a2c_losses`), and the backward pass touches [A, n_states, 4] tables instead of
    every step.

    Args:
        states: [T+1, A, B], actions, alive, rewards: [T, A, B] (time-major, :func:`run_episodes_batched`).
    Returns:
        dict: ``count`` [A, n, 4] steps taken in (s, a), ``return_sum`` [A, n, 4] sum of their
        Monte-Carlo returns ``G_t = sum_{j>=t} gamma^(j-t) r_j``, ``return_sq`` [A, n] sum of G_t^2
        per state, ``num_steps`` [A]; all float64.
    """
    T, A, B = actions.shape
    rewards = rewards * alive
    returns = np.empty((T, A, B))
    g = np.zeros((A, B))
    for t in range(T - 1, -1, -1):
        g = rewards[t] + gamma * g
        returns[t] = g
    size = A * n_states * 4
    idx = states[:-1] + np.arange(A)[None, :, None] * n_states  # agent a's state s: row a * n + s
    idx *= 4
    idx += actions
    idx[~alive] = size  # steps after the end go to one extra bin, dropped below
    idx, returns = idx.reshape(-1), returns.reshape(-1)
    count = np.bincount(idx, minlength=size + 1)[:size].astype(np.float64).reshape(A, n_states, 4)
    return_sum = np.bincount(idx, weights=returns, minlength=size + 1)[:size].reshape(A, n_states, 4)
    return_sq = np.bincount(idx >> 2, weights=returns * returns, minlength=size // 4 + 1)[:size // 4]
    return_sq = return_sq.reshape(A, n_states)
    return dict(count=count, return_sum=return_sum, return_sq=return_sq, num_steps=count.sum((1, 2)))


def a2c_losses(logits: torch.Tensor, values: torch.Tensor, stats: dict, entropy_coef: float,
               value_coef: float) -> tuple[torch.Tensor, dict]:
    """The A2C-MC loss of :func:`erl_lite.evaluate.task.a2c_loss`, one per agent, from the sums of
    :func:`episode_statistics` (the tests check both agree, gradients included).

    With ``N(s, a)`` steps taken in (s, a), ``S(s, a)`` the sum of their returns and ``Q(s)`` the sum
    of the squared returns at s, over the ``n`` steps of the batch:
    ``policy = -sum_{s,a} log pi(a|s) (S(s,a) - V(s) N(s,a)) / n`` with V detached,
    ``value = sum_s (Q(s) - 2 V(s) S(s) + N(s) V(s)^2) / n``, ``entropy = sum_s N(s) H(pi(.|s)) / n``.

    Args:
        logits: [A, n_states, 4], values: [A, n_states] the agents' tables.
    Returns:
        ([A] losses ``policy + value_coef value - entropy_coef entropy``, dict of [A] numpy arrays:
        policy_loss, value_loss, entropy).
    """
    count, return_sum = torch.as_tensor(stats["count"]), torch.as_tensor(stats["return_sum"])
    n = torch.as_tensor(stats["num_steps"]).clamp(min=1.0)
    logits, values = logits.double(), values.double()
    logp = torch.log_softmax(logits, -1)
    entropy_all = -(logp.exp() * logp).sum(-1)  # [A, n_states]
    n_s, sum_s = count.sum(-1), return_sum.sum(-1)
    policy_loss = -(logp * (return_sum - values.detach()[..., None] * count)).sum((1, 2)) / n
    value_loss = (torch.as_tensor(stats["return_sq"]) - 2 * values * sum_s + n_s * values ** 2).sum(1) / n
    entropy = (n_s * entropy_all).sum(1) / n
    loss = policy_loss + value_coef * value_loss - entropy_coef * entropy
    info = {k: x.detach().numpy().copy() for k, x in
            (("policy_loss", policy_loss), ("value_loss", value_loss), ("entropy", entropy))}
    return loss, info


# --- the rewards ------------------------------------------------------------------------------
def reward_env(env: GridWorld, goal: int, variant: str, phi: np.ndarray | None, cfg: ShapingConfig,
               base: GridWorldEnv | None = None) -> GoalReward:
    """The gymnasium env of ``variant``: a GridWorldEnv of ``env`` (or ``base``) wrapped in its GoalReward."""
    _, kind = VARIANTS[variant]
    scale = None
    if phi is not None:
        scale = (mean_scale(phi, goal) if cfg.scale == "mean" else 1.0) / cfg.reward_scale
    base = GridWorldEnv(layout="\n".join(env.layout)) if base is None else base
    return GoalReward(base, goal, kind, phi=phi, eps=cfg.eps, scale=scale, weight=cfg.mix_weight)


def source_phi(env: GridWorld, goal: int, source: str | None, embeddings: dict, seed: int) -> np.ndarray | None:
    """phi [n_states, d] of ``source`` for agent seed ``seed`` (``embeddings``: {(source, seed): [n, d]})."""
    if source is None:
        return None
    if source == "position":
        return env.cells.astype(np.float64)
    if source == "bfs":
        return env.distances(goal)[:, None].astype(np.float64)
    return embeddings[source, seed]


# --- what a reward says before any agent learns on it (exact) ---------------------------------------
def greedy_ascent(env: GridWorld, table: np.ndarray, start: int | None = None) -> np.ndarray:
    """The states a walker visits moving, from ``start`` (default s0), to whichever neighbour has the
    highest reward ``table`` [n_states] (the first of equals), as long as that is higher than where
    it stands: it ends at the goal or at a local maximum of the reward.

    Returns:
        [k] states, ``start`` first; the reward strictly increases along them.
    """
    s = env.start if start is None else int(start)
    path = [s]
    while True:
        nxt = env.transitions[s][np.argmax(table[env.transitions[s]])]
        if table[nxt] <= table[s]:
            return np.array(path)
        s = int(nxt)
        path.append(s)


def reward_rank(env: GridWorld, table: np.ndarray, goal: int) -> float:
    """Spearman rho between the reward of entering each state and minus its BFS distance to the goal:
    1 when the reward orders every state as the walls do."""
    from ..metrics import spearman

    return spearman(table, -env.distances(goal))


# --- training ---------------------------------------------------------------------------------
@one_torch_thread
def train_shaping(cfg: ShapingConfig, embeddings: dict, progress: bool = False) -> dict:
    """Train every (variant, seed) agent of ``cfg`` together; their learning curves.

    Args:
        embeddings: {(source, seed): [n_states, d]} the frozen representations the variants use.
    Returns:
        dict: ``variants``, ``seeds`` [A] (agent a is variant ``variants[a // num_seeds]``, seed
        ``seeds[a]``), ``reward_tables`` [A, n_states]; per batch, [A, num_batches] arrays:
        ``steps`` (cumulative environment steps), ``success`` (fraction of the batch's episodes that
        reached the goal), ``goal_return`` (mean over episodes of gamma^(t-1) if g was reached at
        step t, else 0: the sparse task's discounted return), ``return`` (mean discounted return of
        the variant's own reward), ``length`` (mean episode length), ``entropy``; ``visits``
        [A, n_states] the visits of each state in the last batch, ``policy`` [A, n_states, 4] the
        action probabilities it was collected with; ``goal``; ``wall_s``.
    """
    from tqdm.auto import tqdm

    env = GridWorld.load(cfg.env)
    goal = goal_state(env, cfg.goal)
    variants, seeds = cfg.variants, cfg.seeds
    agent_variant = [v for v in variants for _ in seeds]
    agent_seed = np.array([s for _ in variants for s in seeds])
    slot = np.tile(np.arange(len(seeds)), len(variants))  # agent -> its seed's random stream
    base = GridWorldEnv(layout="\n".join(env.layout))
    wrappers = [reward_env(env, goal, v, source_phi(env, goal, VARIANTS[v][0], embeddings, s), cfg, base)
                for v, s in zip(agent_variant, agent_seed)]
    tables = np.stack([w.reward_table() for w in wrappers])  # [A, n]
    terminal = wrappers[0].success(np.arange(env.n_states))
    A, B, T = len(wrappers), cfg.num_episodes, cfg.episode_length

    net = StackedDeepAgents.from_seeds(agent_features(env, cfg.agent_input), agent_seed, cfg.hidden)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    rngs = [np.random.default_rng(s) for s in seeds]
    starts = np.full((A, B), env.start, dtype=np.int64)
    discount = cfg.gamma ** np.arange(T)
    state_offset = (np.arange(A) * env.n_states)[None, :, None]  # [1, A, 1]: agent a's row of flat_tables
    flat_tables = tables.reshape(-1)
    curve = {k: np.zeros((A, cfg.num_batches)) for k in CURVE_KEYS}
    used = np.zeros(A, dtype=np.int64)
    t0 = time.perf_counter()
    for i in tqdm(range(cfg.num_batches), disable=not progress, desc=f"shaping {env.name}"):
        # --- collect B episodes per agent, all A x B at once; the draws of seed k are shared by its variants
        logits, values = net.tables()
        uniforms = np.stack([r.random((T, B)) for r in rngs], 1)[:, slot]  # [T, A, B]
        probs = softmax(logits.detach().numpy())
        batch = run_episodes_batched(env.transitions, terminal, probs, starts, uniforms)
        alive = batch["alive"]  # [T, A, B]
        rewards = flat_tables[batch["states"][1:] + state_offset] * alive  # r(s_tp1) of agent a, 0 after the end
        # --- A2C-MC loss of every agent, one Adam step for all
        stats = episode_statistics(batch["states"], batch["actions"], alive, rewards, cfg.gamma, env.n_states)
        loss, info = a2c_losses(logits, values, stats, cfg.entropy_coef, cfg.value_coef)
        opt.zero_grad()
        loss.sum().backward()
        opt.step()
        # --- log, per agent
        length = alive.sum(0)  # [A, B]
        used += length.sum(1)
        success = batch["success"]
        curve["steps"][:, i] = used
        curve["success"][:, i] = success.mean(1)
        curve["goal_return"][:, i] = (success * cfg.gamma ** np.maximum(length - 1, 0)).mean(1)
        curve["return"][:, i] = np.einsum("t,tab->a", discount, rewards) / B
        curve["length"][:, i] = length.mean(1)
        curve["entropy"][:, i] = info["entropy"]
    seen = np.concatenate([np.ones((1, A, B), bool), alive])  # s_0 and every state entered
    visits = np.bincount((batch["states"] + state_offset)[seen], minlength=A * env.n_states).reshape(A, -1)
    out = dict(curve, variants=list(variants), seeds=agent_seed, reward_tables=tables, visits=visits,
               policy=probs, goal=goal, wall_s=time.perf_counter() - t0)
    return out


# --- cached runs, every maze --------------------------------------------------------------------
def representation_specs(env: str, seeds, budget: str, variants=FIGURE_VARIANTS) -> list[tuple]:
    """[(source, seed, spec)] of the stored representations the variants need: the specs of the
    evaluation chapter (``spec(env, seed, budget, **protocol.REPRESENTATIONS[source])``)."""
    sources = sorted({VARIANTS[v][0] for v in variants} & set(REPRESENTATIONS))
    return [(src, s, spec(env=env, seed=s, budget=budget, **REPRESENTATIONS[src])) for src in sources
            for s in seeds]


def get_result(cfg: ShapingConfig, embeddings: dict, store: RunStore | None = None,
               progress: bool = False) -> dict:
    """The curves of ``cfg`` from the run store, trained (and stored) only if absent."""
    store = RunStore() if store is None else store

    def run(tmp: Path):
        out = train_shaping(cfg, embeddings, progress=progress)
        arrays = {k: np.asarray(v) for k, v in out.items() if k not in ("variants", "wall_s")}
        np.savez_compressed(tmp / "curves.npz", **arrays)
        write_json(tmp / "config.json", C.to_dict(cfg))
        write_json(tmp / "metrics.json", {"wall_s": float(out["wall_s"])})

    path = store.get_or_run(cfg, run, kind="shaping")
    with np.load(path / "curves.npz") as f:
        out = {k: f[k] for k in f.files}
    out["variants"] = list(cfg.variants)
    out["wall_s"] = json.loads((path / "metrics.json").read_text())["wall_s"]
    out["config"] = cfg
    return out


def _worker(item):
    cfg, embeddings, root = item
    get_result(cfg, embeddings, RunStore(root))
    return True


def get_embeddings(envs=ENVS, seeds=None, budget: str | None = None, variants=FIGURE_VARIANTS,
                   processes: int | None = None, progress: bool = True,
                   store: RunStore | None = None) -> tuple[dict, dict]:
    """The frozen representations the variants need, from the run store (trained if missing, all
    mazes' at once, ``processes`` at a time, by :func:`erl_lite.experiments.get_runs`).

    Args:
        seeds: representation seeds (default the budget's, config.EVAL_BUDGET_SEEDS).
    Returns:
        ({env: {(source, seed): embedding [n_states, d]}}, {env: [(source, seed, run-store id)]}).
    """
    budget = C.get_budget(budget)
    store = RunStore() if store is None else store
    seeds = range(C.EVAL_BUDGET_SEEDS[budget]) if seeds is None else seeds
    needed = [(e, src, s, sp) for e in envs for src, s, sp in representation_specs(e, seeds, budget, variants)]
    runs = get_runs([sp for *_, sp in needed], processes=processes, progress=progress, store=store)
    embeddings, ids = {e: {} for e in envs}, {e: [] for e in envs}
    for (e, src, s, sp), run in zip(needed, runs):
        embeddings[e][src, s] = run["embedding"]
        ids[e].append((src, s, run_id(sp, store)))
    return embeddings, ids


def get_shaping(envs=ENVS, budget: str | None = None, variants=FIGURE_VARIANTS, processes: int | None = None,
                progress: bool = True, store: RunStore | None = None, **overrides) -> dict:
    """Reward-shaping curves of every maze in ``envs``, from the run store.

    The representations come from :func:`get_embeddings` (the evaluation chapter's runs); the
    missing mazes are trained ``processes`` at a time (:func:`erl_lite.experiments.run_parallel`).

    Args:
        overrides: ShapingConfig fields (``seeds=(0, 1)``, ``num_batches=...``, ``episode_length=...``).
    Returns:
        {env: the dict of :func:`train_shaping` plus ``config``}.
    """
    budget = C.get_budget(budget)
    store = RunStore() if store is None else store
    if processes is None and budget == "smoke":
        processes = 1  # smoke runs take a second; starting a process (importing torch) takes seconds
    cfgs = {e: shaping_preset(e, budget, variants=tuple(variants), **overrides) for e in envs}
    seeds = sorted({s for cfg in cfgs.values() for s in cfg.seeds})
    embeddings, ids = get_embeddings(envs, seeds, budget, variants, processes, progress, store)
    cfgs = {e: C.replace(cfgs[e], representation_ids=tuple(r for r in ids[e] if r[1] in cfgs[e].seeds))
            for e in envs}
    missing = [(cfgs[e], embeddings[e], store.root) for e in envs if not store.has(cfgs[e], kind="shaping")]
    missing.sort(key=lambda m: -GridWorld.load(m[0].env).n_states * m[0].episode_length)  # longest first
    run_parallel(_worker, missing, processes, progress, desc=f"shaping: {len(missing)} mazes")
    return {e: get_result(cfgs[e], embeddings[e], store) for e in envs}


# --- curves and verdicts --------------------------------------------------------------------------
def agent_rows(result: dict, variant: str) -> np.ndarray:
    """Indices of the agents of ``variant`` in ``result`` (one per seed, in seed order)."""
    v = result["variants"].index(variant)
    k = len(result["seeds"]) // len(result["variants"])
    return np.arange(v * k, (v + 1) * k)


def ema(y: np.ndarray, weight: float = 0.9) -> np.ndarray:
    """Exponential smoothing as in the paper's figures (TensorBoard's): ``s_i = w s_{i-1} + (1-w) y_i``,
    ``s_0 = y_0``; y [..., M] (NaN-padded at the end: the padding stays NaN)."""
    y = np.asarray(y, float)
    out = np.empty_like(y)
    out[..., 0] = y[..., 0]
    for i in range(1, y.shape[-1]):
        prev = out[..., i - 1]
        out[..., i] = np.where(np.isnan(y[..., i]), np.nan, weight * prev + (1 - weight) * y[..., i])
    return out


def on_step_grid(result: dict, variant: str, key: str = "success", num_points: int = 100,
                 smooth: float | None = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """The curves of ``variant`` against environment steps: (x [P], ys [num_seeds, P]).

    Each seed's curve (smoothed by :func:`ema` first, unless ``smooth`` is None) is linearly
    interpolated at P equally spaced step counts, from the last seed's first batch to the first
    seed's last batch (the steps every seed covered), so that seeds are averaged at equal steps.
    """
    rows = agent_rows(result, variant)
    steps, ys = result["steps"][rows], result[key][rows]
    ys = ema(ys, smooth) if smooth is not None else ys
    x = np.linspace(np.nanmax(steps[:, 0]), np.nanmin(np.nanmax(steps, 1)), num_points)
    out = []
    for st, y in zip(steps, ys):
        keep = ~np.isnan(st)
        out.append(np.interp(x, st[keep], y[keep]))
    return x, np.array(out)


def final_values(result: dict, variant: str, key: str = "success", fraction: float = 0.1) -> list[np.ndarray]:
    """Per seed, the ``key`` of its last ``fraction`` of batches (``fraction=1``: the whole run):
    a list of [k] arrays, k = max(1, round(fraction * num_batches))."""
    out = []
    for a in agent_rows(result, variant):
        y = result[key][a][~np.isnan(result[key][a])]
        out.append(y[-max(1, int(round(fraction * len(y)))):])
    return out


def compare_variants(results: dict, env: str, a: str, b: str, key: str = "success",
                     fraction: float = 0.1) -> dict:
    """``a`` against ``b`` on ``env`` by :func:`erl_lite.evaluate.protocol.compare` (the bootstrap interval
    of the difference of seed means against 0), on each seed's mean ``key`` over its last ``fraction`` of
    batches."""
    curves = {(env, v): [{key: y} for y in final_values(results[env], v, key, fraction)] for v in (a, b)}
    return compare(curves, env, a, b, key=key, fraction=1.0)


# The paper's claims on Figure 7 (Section 4.2.1), as (ours, other, what the paper says).
CLAIMS = (
    ("erl-dense", "sparse", "the sparse reward gives no signal; ours dense does"),
    ("erl-mix", "sparse", "the sparse reward gives no signal; ours mix does"),
    ("erl-dense", "l2", "the L2 reward is deceptive (it ignores the walls)"),
    ("erl-dense", "laprep-dense", "Lap-rep (non-uniform prior) fails to guide the agent"),
    ("erl-mix", "laprep-mix", "Lap-rep (non-uniform prior) fails to guide the agent"),
    ("erl-dense", "laprep-uniform-dense", "Lap-rep fails even with the uniform prior"),
    ("erl-mix", "laprep-uniform-mix", "Lap-rep fails even with the uniform prior"),
)
# Our question, not the paper's claim: does ours guide the agent better than ALLO's reward (same prior)?
ALLO_CLAIMS = (
    ("erl-dense", "allo-dense", "ours dense above ALLO dense (not in the paper)"),
    ("erl-mix", "allo-mix", "ours mix above ALLO mix (not in the paper)"),
)


def verdicts(results: dict, fraction: float = 0.1, key: str = "success", claims=CLAIMS) -> list[dict]:
    """Every claim of ``claims`` (:data:`CLAIMS`, or :data:`ALLO_CLAIMS`) on every maze of ``results``,
    on the final success rate (each
    seed's mean over its last ``fraction`` of batches), or on another per-episode ``key`` where higher
    is better (``progress``: how far along the corridor the SAC agents got).

    Each row is :func:`compare_variants`'s dict plus ``claim`` and ``holds`` (ours is ``above``).
    """
    rows = []
    for env in results:
        for a, b, claim in claims:
            if a in results[env]["variants"] and b in results[env]["variants"]:
                c = compare_variants(results, env, a, b, key, fraction)
                rows.append(dict(c, claim=claim, holds=c["verdict"] == "above"))
    return rows


def describe(results: dict, env: str, fraction: float = 0.1, unit: str = "batches") -> str:
    """One sentence per maze from the numbers: each variant's final success rate (mean over seeds), over
    the last ``fraction`` of its ``unit`` (batches of episodes here, episodes for SAC's curves)."""
    parts = []
    for v in results[env]["variants"]:
        f = np.array([y.mean() for y in final_values(results[env], v, "success", fraction)])
        parts.append(f"{v} {f.mean():.0%}")
    n = len(results[env]["config"].seeds)
    return (f"{env}: goal reached in the last {fraction:.0%} of the {unit} (mean of {n} seeds): "
            + ", ".join(parts) + ".")
