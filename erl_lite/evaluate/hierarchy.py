"""Frozen skills against Deep Covering Options under a sparse reward (Sec. 4.2.2, Figure 8).

A discrete high-level policy may only call one of 8 frozen low-level
policies; it is trained by A2C with Monte-Carlo returns (no discount),
batches of 8 episodes, RMSprop with lr 1e-3 (Appendix B.2.2), to reach the
goal at the far end of the maze from s0 with the sparse reward
``1[s' = g]`` only. An episode has the maze's ERL batch length K, split
into L = K / c calls of c steps (the ERL preset's c), the proportion of the
paper's 5 calls of 200 steps; it ends at g.

The low-level sets (:func:`low_level_sets`):

* ``ours``: the 8 directional skills pi_low(a | s, delta) trained by
  :func:`erl_lite.skills.train_skills` on the **frozen** phi of the ERL run
  of the same seed (non-uniform prior). The stored gridworld ERL runs keep
  phi but not pi_low, so pi_low is retrained on that phi, from the uniform
  prior (:class:`HierarchyConfig` says why; the chapter too); a skill runs its
  c steps.
* ``dco``: 8 options of :func:`erl_lite.dco.covering_options`, each from its
  own uniform-prior data set; an option that reaches its termination set
  stays there for the rest of its call, and the high-level policy cannot call
  an option in its termination set (its initiation set is the rest).
* ``ours-random`` and ``dco-random``: the same sets called uniformly at random
  (among the available ones): the floor.

Every agent of a maze (variant x seed) steps together: the walkers of all
agents move through ``env.transitions`` in one numpy step (a loop over time
only), and the high-level policies are stacked MLPs ([A, ...] weights,
one-hot input, two tanh layers, a softmax head and a value head) updated by
one RMSprop (elementwise, so A independent optimisers). Agent seed k draws
its initial weights from seed k alone; the episodes' random numbers come
from one generator for the whole maze, so a seed's curve depends on its
batch-mates' draws (not on their weights).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from .. import config as C
from ..dco import covering_options
from ..envs.gridworld import GridWorld
from ..networks import one_torch_thread, tanh
from .task import goal_state

VARIANTS = ("ours", "dco", "ours-random", "dco-random")
LABELS = {"ours": "ours: 8 directional skills", "dco": "DCO: 8 covering options",
          "ours-random": "ours, called at random", "dco-random": "DCO, called at random"}
CURVE_KEYS = ("success", "closest")


@dataclass(frozen=True)
class HierarchyConfig:
    """The high-level agents of one maze: every variant and seed, trained together."""

    env: str = "umaze"
    """maze name"""
    num_batches: int = 250
    """updates of each high-level policy (batches of num_episodes episodes)"""
    num_episodes: int = 8
    """episodes per batch (Appendix B.2.2: 8)"""
    lr: float = 1e-3
    """RMSprop learning rate (Appendix B.2.2)"""
    # Not in the paper: its entropy coefficient of pi_hi is not given.
    entropy: float = 0.01
    """entropy bonus of the high-level policy"""
    value_coef: float = 0.5
    """weight of the value loss"""
    hidden: int = 64
    """width of the two hidden tanh layers of the high-level policy"""
    seeds: tuple = (0, 1, 2, 3, 4)
    """agent seeds; seed k calls the skills of ERL run k and the options of DCO seed k"""
    dco_samples: int = 500_000
    """transitions of each DCO option's own uniform-prior data set (the paper: 500,000)"""
    skill_updates: int = 400
    """updates of train_skills for our pi_low on the frozen phi"""
    # Departure: Algorithm 1 trains pi_low over thousands of updates while its walkers spread from s0 to
    # the whole maze; a 400-update retrain from the non-uniform prior on the frozen phi never gets
    # there (U-maze, seed 0, book phi: the best skill per call stops 30 steps from g). The uniform
    # prior gives the retrained skills the coverage ERL's own pi_low had at the end of training.
    skill_prior: str = "uniform"
    """start states of the skill retrain: uniform (see above) or nonuniform"""


def hierarchy_preset(env: str, budget: str | None = None, **overrides) -> HierarchyConfig:
    """The config of ``env`` at ``budget``: batches, seeds, DCO data and skill updates."""
    budget = C.get_budget(budget)
    cfg = HierarchyConfig(env=env, num_batches=C.HIERARCHY_BUDGET_BATCHES[budget],
                          seeds=tuple(range(C.EVAL_BUDGET_SEEDS[budget])),
                          dco_samples=C.DCO_BUDGET_SAMPLES[budget],
                          skill_updates=C.SKILL_UPDATES[budget])
    return C.replace(cfg, **overrides)


def call_geometry(env: str, budget: str | None = None) -> tuple[int, int]:
    """(c, L): the ERL preset's skill length and number of calls K / c."""
    erl_cfg = C.erl_preset(env, budget)
    c = erl_cfg.skill_length
    return c, -(-erl_cfg.horizon // c)


def our_skills(env: GridWorld, phi: np.ndarray, c: int, L: int, num_updates: int,
               seed: int, prior: str = "uniform") -> np.ndarray:
    """pi_low [8, n_states, 4] trained on the frozen ``phi`` [n_states, d]."""
    from ..skills import train_skills

    out = train_skills(env, phi, skill_length=c, num_skills=L, prior=prior,
                       num_updates=num_updates, seed=seed, log_every=max(num_updates, 1))
    _, probs_low = out["agent"].policy_tables()  # [n_states, 8, 4]
    return np.ascontiguousarray(probs_low.transpose(1, 0, 2))


def seed_sets(item: tuple) -> tuple:
    """One seed's two low-level sets (a module-level function, so that worker processes can run it).

    Args:
        item: (cfg, env, phi [n_states, d], c, L, seed).
    Returns:
        (our pi_low [8, n, 4], DCO's policy [8, n, 4], DCO's terminates [8, n] bool, seconds).
    """
    cfg, env, phi, c, L, k = item
    t = time.perf_counter()
    pol = our_skills(env, phi, c, L, cfg.skill_updates, k, cfg.skill_prior)
    opts = covering_options(env, 8, cfg.dco_samples, seed=k)
    return pol, opts["policy"], opts["terminates"], time.perf_counter() - t


def low_level_sets(cfg: HierarchyConfig, env: GridWorld, embeddings: dict, c: int, L: int,
                   processes: int | None = 1) -> dict:
    """{(set, seed): (policy [8, n, 4], terminates [8, n] bool)} of ours and DCO.

    Args:
        embeddings: {seed: ERL phi [n_states, d]} of the maze.
        processes: worker processes for the seeds (:func:`erl_lite.executors.run_parallel`;
            None: every core); each seed's sets are the same wherever they are built.
    """
    return many_low_level_sets([(cfg, env, embeddings, c, L)], processes)[0][0]


def many_low_level_sets(mazes: list[tuple], processes: int | None = None) -> list[tuple[dict, float]]:
    """:func:`low_level_sets` of several mazes, every (maze, seed) one job of one pool.

    Args:
        mazes: [(cfg, env, embeddings, c, L)].
    Returns:
        [(sets, seconds of one core spent on them)] in the order of ``mazes``.
    """
    from ..executors import run_parallel

    items = [(cfg, env, embeddings[k], c, L, k) for cfg, env, embeddings, c, L in mazes for k in cfg.seeds]
    done = iter(run_parallel(seed_sets, items, processes, progress=False))
    out = []
    for cfg, *_ in mazes:
        sets, seconds = {}, 0.0
        for k in cfg.seeds:
            pol, dco_policy, dco_terminates, s = next(done)
            sets["ours", k] = (pol, np.zeros(pol.shape[:2], bool))
            sets["dco", k] = (dco_policy, dco_terminates)
            seconds += s
        out.append((sets, seconds))
    return out


class StackedPolicies(torch.nn.Module):
    """A high-level policies on one-hot states: logits [.., K] and value, weights [A, ...]."""

    def __init__(self, num_agents: int, n_states: int, num_options: int, hidden: int,
                 seeds) -> None:
        super().__init__()
        shapes = dict(w1=(n_states, hidden), w2=(hidden, hidden), w3=(hidden, num_options + 1))
        params = {k: [] for k in shapes}
        for s in seeds:  # agent a's weights from its own seed
            gen = torch.Generator().manual_seed(int(s))
            for k, (i, o) in shapes.items():
                params[k].append((torch.rand(i, o, generator=gen) * 2 - 1) / np.sqrt(i))
        for k in shapes:
            setattr(self, k, torch.nn.Parameter(torch.stack(params[k])))
        self.b1 = torch.nn.Parameter(torch.zeros(num_agents, 1, hidden))
        self.b2 = torch.nn.Parameter(torch.zeros(num_agents, 1, hidden))
        self.b3 = torch.nn.Parameter(torch.zeros(num_agents, 1, num_options + 1))

    def forward(self, states: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """states [A, M] long -> (logits [A, M, K], values [A, M])."""
        rows = torch.arange(states.shape[0])[:, None]
        h = tanh(self.w1[rows, states] + self.b1)
        h = tanh(torch.bmm(h, self.w2) + self.b2)
        out = torch.bmm(h, self.w3) + self.b3
        return out[..., :-1], out[..., -1]


def sample_rows(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One index per row of ``probs`` [..., K] (inverse CDF, vectorised)."""
    u = rng.random(probs.shape[:-1] + (1,))
    idx = (probs.cumsum(-1) < u).sum(-1)
    return np.minimum(idx, probs.shape[-1] - 1)


def rollout(env: GridWorld, policy: np.ndarray, terminates: np.ndarray, option: int,
            starts: np.ndarray, num_steps: int, seed: int = 0) -> np.ndarray:
    """Trajectories [len(starts), num_steps + 1] of low-level policy ``option``
    of a set (policy [K, n, 4], terminates [K, n]), as the high level runs it."""
    rng = np.random.default_rng(seed)
    traj = np.empty((len(starts), num_steps + 1), dtype=np.int64)
    traj[:, 0] = starts
    for t in range(num_steps):
        s = traj[:, t]
        a = sample_rows(policy[option, s], rng)
        traj[:, t + 1] = np.where(terminates[option, s], s, env.transitions[s, a])
    return traj


@one_torch_thread
def train_hierarchy(cfg: HierarchyConfig, env: GridWorld, sets: dict, c: int, L: int,
                    seed: int = 0) -> dict:
    """Train every (variant, seed) high-level agent of :data:`VARIANTS` together.

    Args:
        sets: from :func:`low_level_sets`.
    Returns:
        dict with ``agents`` [(variant, seed)], ``success`` and ``closest``
        [A, num_batches] (fraction of the batch's episodes reaching g; mean over
        them of the smallest BFS distance to g visited), ``goal``, ``c``, ``L``
        and ``wall_s``.
    """
    start_time = time.perf_counter()
    rng = np.random.default_rng(seed)
    agents = [(v, k) for v in VARIANTS for k in cfg.seeds]
    A, E, K, n = len(agents), cfg.num_episodes, 8, env.n_states
    base = [(v.replace("-random", ""), k) for v, k in agents]
    pol = np.stack([sets[b][0] for b in base])  # [A, K, n, 4]
    term = np.stack([sets[b][1] for b in base])  # [A, K, n]
    learns = np.array([not v.endswith("random") for v, _ in agents])
    goal = goal_state(env)
    dist_g = env.distances(goal)
    net = StackedPolicies(A, n, K, cfg.hidden, [k for _, k in agents])
    opt = torch.optim.RMSprop(net.parameters(), lr=cfg.lr)
    a_idx = np.arange(A)[:, None]
    success = np.zeros((A, cfg.num_batches))
    closest = np.zeros((A, cfg.num_batches))
    for b in range(cfg.num_batches):
        # --- collect E episodes per agent, L calls of c steps, all agents at once
        s = np.full((A, E), env.start, dtype=np.int64)
        done = np.zeros((A, E), bool)
        best = np.full((A, E), dist_g[env.start])
        dec_s = np.zeros((A, E, L), np.int64)
        dec_o = np.zeros((A, E, L), np.int64)
        dec_live = np.zeros((A, E, L), bool)
        dec_mask = np.ones((A, E, L, K), bool)
        for j in range(L):
            avail = ~term[a_idx, :, s]  # [A, E, K]
            avail[~avail.any(-1)] = True  # nowhere to go: every option is a no-op
            with torch.no_grad():
                logits, _ = net(torch.as_tensor(s))
            logits = logits.numpy().astype(np.float64)
            logits = np.where(learns[:, None, None], logits, 0.0)
            logits = np.where(avail, logits, -np.inf)
            p = np.exp(logits - logits.max(-1, keepdims=True))
            p /= p.sum(-1, keepdims=True)
            o = sample_rows(p, rng)
            dec_s[..., j], dec_o[..., j], dec_live[..., j] = s, o, ~done
            dec_mask[:, :, j] = avail
            for _ in range(c):
                probs = pol[a_idx, o, s]  # [A, E, 4]
                a = sample_rows(probs, rng)
                stop = term[a_idx, o, s] | done
                s = np.where(stop, s, env.transitions[s, a])
                best = np.minimum(best, dist_g[s])
                done |= s == goal
        success[:, b] = done.mean(1)
        closest[:, b] = best.mean(1)

        # --- A2C with Monte-Carlo returns: G = 1[g reached later in the episode]
        st = torch.as_tensor(dec_s.reshape(A, E * L))
        logits, values = net(st)
        mask = torch.as_tensor(dec_mask.reshape(A, E * L, K))
        logits = logits.masked_fill(~mask, -1e9)
        logp_all = torch.log_softmax(logits, -1)
        o_t = torch.as_tensor(dec_o.reshape(A, E * L))
        logp = logp_all.gather(-1, o_t[..., None])[..., 0]
        ent = -(logp_all.exp() * logp_all.masked_fill(~mask, 0.0)).sum(-1)
        G = torch.as_tensor(np.repeat(done, L, axis=1), dtype=torch.float32)
        live = torch.as_tensor(dec_live.reshape(A, E * L), dtype=torch.float32)
        adv = (G - values).detach()
        per = -(logp * adv) + cfg.value_coef * (G - values) ** 2 - cfg.entropy * ent
        per_agent = (per * live).sum(1) / live.sum(1).clamp(min=1.0)
        loss = (per_agent * torch.as_tensor(learns, dtype=torch.float32)).sum()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return dict(agents=agents, success=success, closest=closest, goal=goal,
                goal_distance=int(env.distances(env.start)[goal]), c=c, L=L,
                wall_s=time.perf_counter() - start_time)


def get_hierarchy(envs=("umaze", "tmaze", "fourrooms"), budget: str | None = None,
                  embeddings: dict | None = None, progress: bool = False,
                  **overrides) -> dict:
    """Figure 8's curves of every maze in ``envs`` at ``budget``.

    Args:
        embeddings: {env: {seed: phi}}; default the ERL runs of the run store
            (``spec("erl", env, seed=k)``, trained if missing).
    Returns:
        {env: the dict of :func:`train_hierarchy` plus ``config``, ``skills_s``
        (seconds of one core to train our pi_low and build the DCO options, every seed's
        summed: the (maze, seed) jobs run on every core, :func:`many_low_level_sets`)}.
    """
    from ..experiments import get_runs, spec

    budget = C.get_budget(budget)
    cfgs = {e: hierarchy_preset(e, budget, **overrides) for e in envs}
    if embeddings is None:
        specs = [(e, k, spec("erl", e, seed=k, budget=budget)) for e in envs
                 for k in cfgs[e].seeds]
        runs = get_runs([sp for *_, sp in specs], progress=progress,
                        processes=1 if budget == "smoke" else None)
        embeddings = {e: {} for e in envs}
        for (e, k, _), r in zip(specs, runs):
            embeddings[e][k] = r["embedding"]
    envs_of = {e: GridWorld.load(e) for e in envs}
    geometry = {e: call_geometry(e, budget) for e in envs}
    built = many_low_level_sets([(cfgs[e], envs_of[e], embeddings[e], *geometry[e]) for e in envs],
                                processes=1 if budget == "smoke" else None)
    out = {}
    for e, (sets, skills_s) in zip(envs, built):
        res = train_hierarchy(cfgs[e], envs_of[e], sets, *geometry[e])
        out[e] = dict(res, config=cfgs[e], skills_s=skills_s, sets=sets)
    return out


def agent_rows(result: dict, variant: str) -> list[int]:
    """Rows of ``result``'s arrays that belong to ``variant`` (one per seed)."""
    return [i for i, (v, _) in enumerate(result["agents"]) if v == variant]


def ema(y: np.ndarray, smooth: float = 0.9) -> np.ndarray:
    """Exponential moving average along the last axis (the paper's 0.9)."""
    y = np.asarray(y, float)
    out = np.empty_like(y)
    acc = y[..., 0]
    for t in range(y.shape[-1]):
        acc = smooth * acc + (1 - smooth) * y[..., t] if t else y[..., 0]
        out[..., t] = acc
    return out


def final_values(result: dict, variant: str, key: str, fraction: float = 0.1) -> np.ndarray:
    """Per seed, the mean of ``key`` over the last ``fraction`` of the batches."""
    y = result[key][agent_rows(result, variant)]
    m = max(1, int(round(fraction * y.shape[1])))
    return y[:, -m:].mean(1)


def verdicts(results: dict, fraction: float = 0.1) -> list[dict]:
    """Per maze, the two checks of the claim, from the last ``fraction`` of training.

    ``ours_reaches``: the mean final success rate of ours is at least 0.5;
    ``dco_fails``: DCO's is below 0.5 and below ours by at least 0.25.
    Over seeds (:mod:`erl_lite.evaluate.verdict`): ``ours_verdict`` and ``dco_verdict``, each mean final
    success against 0.5 by its bootstrap interval, and ``status``, the claim's class: reproduces when ours
    is decided above 0.5 and DCO below, does not when ours is decided below or DCO above, else inconclusive.
    """
    from .verdict import FAILS, INCONCLUSIVE, REPRODUCES, mean_verdict

    rows = []
    for e, res in results.items():
        ours_seeds, dco_seeds = (final_values(res, v, "success", fraction) for v in ("ours", "dco"))
        ours, dco = float(ours_seeds.mean()), float(dco_seeds.mean())
        ours_v, dco_v = mean_verdict(ours_seeds, margin=0.5), mean_verdict(dco_seeds, margin=0.5)
        status = (REPRODUCES if ours_v.status == REPRODUCES and dco_v.status == FAILS else
                  FAILS if ours_v.status == FAILS or dco_v.status == REPRODUCES else INCONCLUSIVE)
        rows.append(dict(env=e, ours_success=ours, dco_success=dco,
                         ours_closest=float(final_values(res, "ours", "closest", fraction).mean()),
                         dco_closest=float(final_values(res, "dco", "closest", fraction).mean()),
                         ours_reaches=ours >= 0.5, dco_fails=dco < 0.5 and ours - dco >= 0.25,
                         ours_verdict=ours_v, dco_verdict=dco_v, status=status))
    return rows
