"""What Algorithm 1 needs from an environment: one *domain* per kind of maze.

:func:`erl_lite.erl.train` is the one implementation of Algorithm 1 (the N-batch
loop with p_rw switching, the rewards of eq. (2) and (3), A2C with MC returns,
the eq. (6) step, snapshots, checkpoints, logging). A domain supplies the parts
that differ between a gridworld and a MuJoCo maze:

* the networks: what phi and the policies read (a one-hot state; the scaled
  position (x, y) and the body's observation) and pi_low's action head (4 moves;
  2 x 5 forces; 8 x 5 torques);
* :meth:`start` / :meth:`next_batch`: the prior (Algorithm 1, line 5);
* :meth:`collect`: N walkers for K steps (lines 4-14) into a :class:`Batch`;
* :meth:`phi_table`: phi at the rows ``batch.keys`` indexes (every state of a
  gridworld; every visited state of a MuJoCo batch);
* :meth:`embedding`, :meth:`log_row`, :meth:`final_metrics`: evaluation (the
  exact BFS ranks of a gridworld; Figure 6's grid of positions in a MuJoCo maze);
* ``state_dict`` / ``load_state_dict``: the walkers, for checkpoints.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from .agent import ContinuousAgent, HierarchicalAgent
from .config import ERLConfig, MujocoERLConfig
from .envs.gridworld import GridWorld
from .envs.priors import make_prior
from .metrics import CoverageTracker, dynamics_rank, pairwise_rank, reach, spearman, spread
from .networks import DenseMLP, Representation


@dataclass
class Batch:
    """One batch of Algorithm 1 (lines 4-14) for N walkers of K = L*c steps.

    Attributes:
        keys: [N, K+1] long rows of :meth:`phi_table` of the visited states.
        dirs: [N, L] directions sampled by pi_hi (meaningless on random-walk rows).
        actions: [N, K] (or [N, K, H]) action indices taken.
        is_rw: [N] bool, True where the walker ran the random policy mu.
        states: [N, K+1] gridworld states, or [N, K+1, 2] positions (m).
        hi_in, low_in: what pi_hi and pi_low read at the visited states (tensors).
        teleport: [N, K] bool, the walker was reset to s0 after that step (None: never).
    """

    keys: np.ndarray
    dirs: np.ndarray
    actions: np.ndarray
    is_rw: np.ndarray
    states: np.ndarray
    hi_in: torch.Tensor | None = None
    low_in: torch.Tensor | None = None
    teleport: np.ndarray | None = None


def sample(cdf: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF sampling: cdf [N, A] rows (last entry 1), u [N] uniforms -> [N] indices."""
    return np.minimum((cdf < u[:, None]).sum(1), cdf.shape[1] - 1)


def collect(transitions: np.ndarray, starts: np.ndarray, is_rw: np.ndarray, probs_hi: np.ndarray,
            probs_low: np.ndarray, skill_length: int, num_skills: int,
            rng: np.random.Generator) -> Batch:
    """Run N gridworld walkers for L*c steps at once: random walks where ``is_rw``, skills elsewhere.

    Args:
        transitions: [n_states, 4] next state per (state, action).
        starts: [N] start states.
        is_rw: [N] bool, walkers that follow the uniformly random policy mu.
        probs_hi: [n_states, |Omega|] pi_hi(delta | s).
        probs_low: [n_states, |Omega|, 4] pi_low(a | s, delta).
        skill_length, num_skills: c and L.
    Returns:
        The :class:`Batch` (``keys`` = ``states``).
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
    return Batch(states, dirs, actions, is_rw, states)


class GridDomain:
    """A gridworld (Section 4.1): one-hot states, 4 moves, transition-table walkers, exact metrics.

    The policies do not change during a batch, so their action probabilities at every
    (state, direction) pair come from one forward per update and :func:`collect` only does
    numpy look-ups; a batch of random walks only (``p_rw = 1``) skips that forward. phi is
    likewise evaluated once on every state and indexed.
    """

    def __init__(self, cfg: ERLConfig, rng: np.random.Generator):
        self.cfg, self.env = cfg, GridWorld.load(cfg.env)
        self.name = self.env.name
        self.prior = make_prior(cfg.prior, self.env, cfg.num_walkers, cfg.p_reset)
        self.coverage = CoverageTracker(self.env)
        D = cfg.num_directions
        self.uniform_tables = np.full((self.env.n_states, D), 1.0 / D), np.full((self.env.n_states, D, 4), 0.25)
        self.states = self.prior.reset(rng)

    def networks(self, gen: torch.Generator):
        cfg, n = self.cfg, self.env.n_states
        phi_net = Representation(n, cfg.dim, cfg.hidden, generator=gen)
        agent = HierarchicalAgent(n, cfg.skill_length, cfg.num_skills, cfg.num_directions, cfg.hidden,
                                  generator=gen, dim=cfg.dim)
        return phi_net, agent

    def next_batch(self, update: int, rng: np.random.Generator) -> None:
        """Algorithm 1, line 5: the prior moves the walkers before the batch."""
        self.starts = self.prior.next_batch(self.states, rng)

    def collect(self, agent: HierarchicalAgent, is_rw: np.ndarray, rng: np.random.Generator, clock) -> Batch:
        cfg = self.cfg
        if is_rw.all():  # only random walks this batch (always when p_rw = 1): mu needs no policy
            probs_hi, probs_low = self.uniform_tables
        else:
            probs_hi, probs_low = agent.policy_tables()  # [n, |Omega|], [n, |Omega|, 4]
        clock("tables")
        batch = collect(self.env.transitions, self.starts, is_rw, probs_hi, probs_low,
                        cfg.skill_length, cfg.num_skills, rng)
        self.states = batch.states[:, -1]
        self.coverage.add(batch.states)
        batch.hi_in = batch.low_in = torch.as_tensor(batch.states)
        return batch

    def phi_table(self, phi_net, batch: Batch) -> torch.Tensor:
        """[n_states, d] phi of every state, with grad."""
        return phi_net.table()

    def embedding(self, phi_net) -> np.ndarray:
        with torch.no_grad():
            return phi_net.table().numpy().astype(np.float32)

    def log_row(self, batch: Batch, embedding: np.ndarray, r_low, skill_cosine: float) -> dict:
        return dict(dynamics_rank=dynamics_rank(embedding, self.env), reach=reach(batch.states, self.env),
                    coverage=self.coverage.coverage)

    def postfix(self, row: dict) -> dict:
        return dict(rank=f"{row['dynamics_rank']:.2f}", reach=row["reach"], cov=f"{row['coverage']:.2f}")

    def final_metrics(self, embedding: np.ndarray) -> dict:
        return dict(pairwise_rank=pairwise_rank(embedding, self.env))

    def result(self, batch: Batch) -> dict:
        return {}

    def state_dict(self) -> dict:
        return dict(coverage=self.coverage.state_dict(), states=self.states.copy())

    def load_state_dict(self, state: dict) -> None:
        self.coverage.load_state_dict(state["coverage"])
        self.states = state["states"]

    def close(self) -> None:
        pass


OBS_CLIP = 10.0  # the ant's velocities, clipped before the networks


class MujocoDomain:
    """A MuJoCo maze (Section 4.2): PointMaze or AntMaze, N bodies stepped together.

    * phi and pi_hi read the position (x, y) scaled to [-1, 1] by the map's half-width
      (``phi_input="xy"``, the positional states of Figure 6), or the position and the
      body's observation (``"full"``);
    * pi_low reads the position and the observation (``low_input="state"``, as the
      gridworld's pi_low reads the whole state), or the observation only (``"proprio"``),
      and the direction delta; it has one softmax head of 5 values per action dimension;
    * a walker that becomes unhealthy (the ant flips over) is reset to s0 inside the batch:
      the step across that reset is a teleport, not a transition: it is left out of the
      random-walk pairs and of the boredom term, gets skill reward ``-fall_penalty``, and
      the high-level return eq. (3) is measured up to the state before it.

    Evaluation: phi on a grid of positions over the free space (the body at rest at s0's
    pose), against the distance along the corridor from s0 (the truth of Figure 6).
    """

    def __init__(self, cfg: MujocoERLConfig, rng: np.random.Generator, threads: int = 1):
        from .envs import mujoco_maze
        self.cfg, self.mm = cfg, mujoco_maze
        if cfg.env == "antmaze":
            from .envs.antmaze import BatchedAnts, ant_task
            task = ant_task(cfg.unhealthy)
            self.walkers = BatchedAnts(cfg.num_walkers, task, threads, cfg.action_scale)
        else:
            from .envs.pointmaze import BatchedPoints, PointMazeTask
            task = PointMazeTask()
            self.walkers = BatchedPoints(cfg.num_walkers, task, threads, cfg.action_scale)
        self.name, self.task = cfg.env, task
        self.corridor = task.corridor
        self.scale = task.geometry.x_center  # half-width of the map (m): positions / scale lie in [-1, 1]
        self.grid_xy = task.geometry.grid(cfg.grid_spacing, margin=task.geometry.scaling / 8)
        rest_obs = self.walkers.observation()[0]  # the walkers start at rest at s0
        rest = np.broadcast_to(rest_obs, (len(self.grid_xy), len(rest_obs)))
        self.grid_in = torch.as_tensor(self.phi_features(self.grid_xy, rest))
        self.cells, self.cell_index = mujoco_maze.coverage_cells(task)
        self.visited = np.zeros(len(self.cells), dtype=bool)
        self.reach_max, self.prior_resets = 0.0, 0

    # --- what the networks read
    def observation(self, obs: np.ndarray) -> np.ndarray:
        return np.clip(obs, -OBS_CLIP, OBS_CLIP).astype(np.float32)

    def phi_features(self, xy: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """[..., 2] (or [..., 2 + obs]) float32 input of phi and pi_hi."""
        pos = (np.asarray(xy) / self.scale).astype(np.float32)
        return pos if self.cfg.phi_input == "xy" else np.concatenate([pos, self.observation(obs)], -1)

    def low_features(self, xy: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """[..., 2 + obs] (or [..., obs]) float32 input of pi_low, besides delta."""
        o = self.observation(obs)
        return o if self.cfg.low_input == "proprio" else np.concatenate([(xy / self.scale).astype(np.float32), o], -1)

    def networks(self, gen: torch.Generator):
        cfg, w = self.cfg, self.walkers
        hi_inp = 2 if cfg.phi_input == "xy" else 2 + w.obs_dim
        low_inp = w.obs_dim + (0 if cfg.low_input == "proprio" else 2)
        phi_net = DenseMLP(hi_inp, cfg.dim, cfg.hidden, gen)
        agent = ContinuousAgent(hi_inp, low_inp, cfg.skill_length, cfg.num_skills, cfg.num_directions,
                                cfg.hidden, gen, cfg.dim, w.action_dim, w.values.shape[1], cfg.obs_norm)
        return phi_net, agent

    # --- Algorithm 1, lines 4-14
    def next_batch(self, update: int, rng: np.random.Generator) -> None:
        """The prior: back to s0 with probability p_reset, else carry on (uniform: anywhere)."""
        if update > 1 or self.cfg.prior == "uniform":
            self.prior_resets += int(self.mm.apply_prior(self.cfg.prior, self.walkers, self.cfg.p_reset, rng).sum())

    def collect(self, agent: ContinuousAgent, is_rw: np.ndarray, rng: np.random.Generator, clock) -> Batch:
        """N walkers, K control steps, the policies fixed during the batch."""
        cfg, w = self.cfg, self.walkers
        c, L, N = cfg.skill_length, cfg.num_skills, cfg.num_walkers
        K, H = c * L, w.action_dim
        V = w.values.shape[1]
        omega = agent.omega.numpy()
        xy = np.empty((N, K + 1, 2))
        obs = np.empty((N, K + 1, w.obs_dim))
        actions = np.empty((N, K, H), dtype=np.int64)
        dirs = np.zeros((N, L), dtype=np.int64)
        teleport = np.zeros((N, K), dtype=bool)
        xy[:, 0], obs[:, 0] = w.xy, w.observation()
        resets_before = w.num_unhealthy
        skills = not is_rw.all()
        for t in range(K):
            if skills:
                if t % c == 0:
                    hi = torch.as_tensor(self.phi_features(xy[:, t], obs[:, t]))
                    dirs[:, t // c] = sample(np.cumsum(agent.probs_hi(hi), -1), rng.random(N))
                    delta = torch.as_tensor(omega[dirs[:, t // c]])
                low = torch.as_tensor(self.low_features(xy[:, t], obs[:, t]))
                cdf = np.cumsum(agent.probs_low(low, delta), -1).reshape(N * H, V)
                a = sample(cdf, rng.random(N * H)).reshape(N, H)
            a_mu = rng.integers(0, V, size=(N, H))
            actions[:, t] = a = np.where(is_rw[:, None], a_mu, a) if skills else a_mu
            clock("collect")
            teleport[:, t] = w.step(w.continuous(a))
            clock("physics")
            xy[:, t + 1], obs[:, t + 1] = w.xy, w.observation()
        self.resets_batch = w.num_unhealthy - resets_before
        idx = self.mm.cells_visited(self.task, self.cell_index, xy)
        self.visited[idx] = True
        feats = self.phi_features(xy, obs)  # [N, K+1, F]
        self.phi_in = torch.as_tensor(feats.reshape(N * (K + 1), -1))
        keys = np.arange(N * (K + 1)).reshape(N, K + 1)
        return Batch(keys, dirs, actions, is_rw, xy, hi_in=torch.as_tensor(feats),
                     low_in=torch.as_tensor(self.low_features(xy, obs)), teleport=teleport)

    def rollout_skills(self, agent: ContinuousAgent, starts_xy: np.ndarray, steps: int,
                       rng: np.random.Generator, greedy: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Every skill of ``agent`` (one per direction of Omega) run for ``steps`` control steps from
        each start, the body at rest in s0's pose there. Needs ``num_walkers = S * |Omega|``.

        Args:
            starts_xy: [S, 2] start positions.
            greedy: take each head's most likely value instead of sampling.
        Returns:
            ([S, |Omega|, steps+1, 2] positions, [S, |Omega|] number of resets to s0 on the way).
        """
        w, omega = self.walkers, agent.omega
        S, D = len(starts_xy), len(omega)
        if w.num_walkers != S * D:
            raise ValueError(f"rollout_skills needs {S * D} walkers (S x |Omega|), the domain has {w.num_walkers}")
        qpos, qvel = w.s0_state()
        for i, xy in enumerate(np.repeat(np.asarray(starts_xy, float), D, 0)):
            q = qpos.copy()
            q[:2] = xy
            w.set_state(i, q, qvel)
        delta = omega[np.tile(np.arange(D), S)]
        out = np.empty((S * D, steps + 1, 2))
        resets = np.zeros(S * D, dtype=int)
        out[:, 0] = w.xy
        for t in range(steps):
            probs = agent.probs_low(torch.as_tensor(self.low_features(w.xy, w.observation())), delta)
            if greedy:
                a = probs.argmax(-1)
            else:
                H, V = probs.shape[1:]
                a = sample(np.cumsum(probs, -1).reshape(-1, V), rng.random(S * D * H)).reshape(S * D, H)
            resets += w.step(w.continuous(a))
            out[:, t + 1] = w.xy
        return out.reshape(S, D, steps + 1, 2), resets.reshape(S, D)

    def phi_table(self, phi_net, batch: Batch) -> torch.Tensor:
        """[N*(K+1), d] phi of every visited state, with grad (``batch.keys`` indexes it); with
        ``representation="position"`` the scaled position itself, without grad (phi is not trained)."""
        if self.cfg.representation == "position":
            return torch.as_tensor((batch.states / self.scale).reshape(-1, 2), dtype=torch.float32)
        return phi_net(self.phi_in)

    # --- evaluation
    def embedding(self, phi_net) -> np.ndarray:
        """[M, d] phi on the grid of positions."""
        if self.cfg.representation == "position":
            return (self.grid_xy / self.scale).astype(np.float32)
        with torch.no_grad():
            return phi_net(self.grid_in).numpy().astype(np.float32)

    def log_row(self, batch: Batch, embedding: np.ndarray, r_low, skill_cosine: float) -> dict:
        progress = self.corridor.progress(batch.states)  # [N, K+1] metres along the corridor
        reach_batch = float(progress.max())
        self.reach_max = max(self.reach_max, reach_batch)
        ranks = figure6_ranks(self.grid_xy, embedding, self.task)
        steps = batch.teleport.size
        return dict(dynamics_rank=ranks["s0"], rank_far_end=ranks["far_end"], reach=reach_batch,
                    reach_max=self.reach_max, coverage=float(self.visited.mean()),
                    resets=int(self.walkers.num_unhealthy), resets_batch=int(self.resets_batch),
                    resets_per_1000=1000.0 * self.resets_batch / steps, prior_resets=self.prior_resets,
                    phi_spread=spread(embedding),
                    r_low=float(r_low.mean()) if len(r_low) else 0.0, skill_cosine=skill_cosine)

    def postfix(self, row: dict) -> dict:
        return dict(rank=f"{row['dynamics_rank']:.2f}", reach=f"{row['reach_max']:.1f}m",
                    cov=f"{row['coverage']:.2f}", resets=row["resets_batch"])

    def final_metrics(self, embedding: np.ndarray) -> dict:
        return dict(corridor_length=self.corridor.length, num_grid=len(self.grid_xy), num_cells=len(self.cells))

    def result(self, batch: Batch) -> dict:
        return dict(grid_xy=self.grid_xy.astype(np.float32), trajectories=batch.states.astype(np.float32))

    def state_dict(self) -> dict:
        return dict(walkers=self.walkers.state_dict(), visited=self.visited.copy(), reach_max=self.reach_max,
                    prior_resets=self.prior_resets)

    def load_state_dict(self, state: dict) -> None:
        self.walkers.load_state_dict(state["walkers"])
        self.visited, self.reach_max = state["visited"], state["reach_max"]
        self.prior_resets = state["prior_resets"]

    def close(self) -> None:
        self.walkers.close()


def figure6_ranks(xy: np.ndarray, phi: np.ndarray, task) -> dict:
    """Spearman rho between ``||phi(x) - phi(end)||`` and the distance along the corridor from
    that end, over the [M, 2] grid ``xy``, for both ends of the U (the grid point nearest s0 and
    the one nearest the goal end): {"s0": rho, "far_end": rho, "best": max}."""
    corridor = task.corridor
    progress = corridor.progress(xy)
    out = {}
    for name, end, truth in (("s0", task.s0_xy, progress), ("far_end", task.goal_xy, corridor.length - progress)):
        k = np.linalg.norm(xy - end, axis=1).argmin()
        out[name] = spearman(np.linalg.norm(phi - phi[k], axis=1), truth)
    out["best"] = max(out["s0"], out["far_end"])
    return out


def make_domain(cfg, rng: np.random.Generator, threads: int = 1):
    """The domain of ``cfg``: :class:`MujocoDomain` for a :class:`MujocoERLConfig`, else :class:`GridDomain`."""
    return MujocoDomain(cfg, rng, threads) if isinstance(cfg, MujocoERLConfig) else GridDomain(cfg, rng)
