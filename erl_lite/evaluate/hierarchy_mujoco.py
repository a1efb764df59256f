"""Figure 8 in the MuJoCo mazes: frozen skills against DCO options, sparse reward (Sec. 4.2.2, App. B.2.2).

A discrete high-level policy may only call one of 8 frozen low-level policies; an
episode is 1,000 control steps as **5 calls of 200 steps** (Appendix B.2.2), from
s0, with the sparse reward ``1[||s' - g|| <= eps]`` only (the episode ends at g, so
the Monte-Carlo return of every call is 1 if g is reached later in the episode and
0 otherwise: no discount). A2C with those returns, batches of 8 episodes, RMSprop
lr 1e-3; 5 seeds.

The low-level sets (:class:`OurSkills`, :class:`DCOOptions`):

* ``ours``: the 8 directional skills pi_low(a | s, delta) of the stored ERL run of
  the maze (``results/pointmaze/erl-nonuniform-s<k>`` for high-level seed k;
  the one AntMaze run ``results/antmaze/erl-ppo-s0`` for every seed), sampled
  head by head as in training; a skill runs its whole 200-step call;
* ``dco``: 8 options of :mod:`erl_lite.dco_mujoco` per seed (PointMaze only), each
  trained on its own uniform-prior data set; an option in its termination set holds
  still (zero force) for the rest of its call, and the high-level policy cannot call
  an option whose termination set holds the current state;
* ``ours-random``, ``dco-random``: the same sets called uniformly at random (the floor).

Every agent (variant x seed) x episode is one walker of one batched stepper
(:class:`~erl_lite.envs.pointmaze.BatchedPoints` or
:class:`~erl_lite.envs.antmaze.BatchedAnts`); the high-level policies are stacked
MLPs on the scaled position (x, y) ([A, ...] weights, two tanh layers, a softmax head
and a value head), agent seed k initialised from seed k alone. Curves per batch:
``success`` (fraction of the 8 episodes reaching g) and ``closest`` (mean over them
of the smallest distance to g reached in the episode, m: :func:`distance_to_goal`, along the
corridor; 0 once g is reached).

The runs are too long for the book's build: ``python -m erl_lite hierarchy --env
pointmaze --budget book --out results/pointmaze/fig8`` stores them (resumable, with
provenance), and chapter 11 and ``figure fig8`` read them.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .. import config as C
from ..networks import one_torch_thread, tanh
from .hierarchy import agent_rows, final_values  # the gridworld panels' layout of agents and curves

VARIANTS = ("ours", "dco", "ours-random", "dco-random")
LABELS = {"ours": "ours: 8 directional skills", "dco": "DCO: 8 covering options",
          "ours-random": "ours, called at random", "dco-random": "DCO, called at random"}
ENV_VARIANTS = {"pointmaze": VARIANTS, "antmaze": ("ours", "ours-random")}
STORED_ERL = {"pointmaze": "pointmaze/erl-nonuniform-s{seed}", "antmaze": "antmaze/erl-ppo-s0"}
STORED_DIR = {"pointmaze": "pointmaze/fig8", "antmaze": "antmaze/fig8"}


@dataclass(frozen=True)
class MujocoHierarchyConfig:
    """Figure 8's high-level agents in one MuJoCo maze: every variant and seed, trained together."""

    env: str = "pointmaze"
    """pointmaze or antmaze"""
    num_batches: int = 1000
    """updates of each high-level policy (batches of num_episodes episodes)"""
    num_episodes: int = 8
    """episodes per batch (Appendix B.2.2: 8)"""
    num_calls: int = 5
    """calls of a low-level policy per episode (Appendix B.2.2: 5)"""
    call_length: int = 200
    """control steps per call (Appendix B.2.2: 200)"""
    lr: float = 1e-3
    """RMSprop learning rate (Appendix B.2.2)"""
    # Not in the paper: its entropy coefficient of pi_hi is not given (the gridworld panels' value).
    entropy: float = 0.01
    """entropy bonus of the high-level policy"""
    value_coef: float = 0.5
    """weight of the value loss"""
    hidden: int = 64
    """width of the two hidden tanh layers of the high-level policy"""
    seeds: tuple = (0, 1, 2, 3, 4)
    """high-level seeds; seed k calls ERL run k's skills (PointMaze) and DCO seed k's options"""
    variants: tuple = VARIANTS
    """which agents are trained"""
    dco_budget: str = "book"
    """the DCO options' budget (DCO_BUDGETS)"""
    seed: int = 0
    """seed of the episodes' random numbers"""

    def __post_init__(self):
        C.check_choice(self, "env", tuple(ENV_VARIANTS))
        for name in ("num_batches", "num_episodes", "num_calls", "call_length", "hidden"):
            C.check_positive_int(self, name)
        unknown = set(self.variants) - set(ENV_VARIANTS[self.env])
        if unknown:
            raise ValueError(f"variants {sorted(unknown)} are not available in {self.env}")


# The book's budgets, chosen from measured times (benchmarks/dco_throughput.py, stored as
# results/pointmaze/fig8/throughput.json). Per DCO option on this 2-core machine: the data set 2.1 s
# per 100,000 samples, Lap-rep 4.6 ms an Adam step, DDPG 3.1 ms a gradient step (SB3, 64 x 64); 2-3x
# that under the load of the book's other runs. The paper's 500,000 samples, 10,000 Lap-rep and 50,000
# DDPG steps are 210 s an option, 2.3 h for the 40 options (8 per seed, 5 seeds); the book takes
# 100,000 samples (twice Jinnai et al.'s 50,000), 2,000 Lap-rep steps (Figure 6's rho 0.98 in
# laprep_mujoco's measurements) and 4,000 DDPG steps: 24 s an option, 9x less.
DCO_BUDGETS = {"smoke": dict(num_batches=1, num_walkers=8, horizon=50, laprep_updates=20,
                             ddpg_gradient_steps=20),
               "book": dict(num_batches=16, laprep_updates=2000, ddpg_gradient_steps=4000),
               "paper": dict(laprep_updates=10000, ddpg_gradient_steps=50000)}
# High-level agents at the book budget: 50 batches (400 episodes an agent) in the PointMaze, ~4 min a
# seed (4 variants x 8 episodes x 1,000 steps a batch); 20 batches (160 episodes) in AntMaze, ~5 min a
# seed (2 variants); both with 2 seeds at a time on 2 shared cores. The paper's length is not given.
HIERARCHY_BUDGETS = {"smoke": dict(num_batches=2, seeds=(0, 1), call_length=10),
                     "book": dict(num_batches=50), "paper": {}}
ANTMAZE_BUDGETS = {"smoke": dict(num_batches=2, seeds=(0, 1), call_length=10),
                   "book": dict(num_batches=20), "paper": {}}


def hierarchy_preset(env: str, budget: str | None = None, **overrides) -> MujocoHierarchyConfig:
    """The config of ``env`` at ``budget`` (smoke: 2 batches, 2 seeds, calls of 10 steps)."""
    budget = C.get_budget(budget)
    table = ANTMAZE_BUDGETS if env == "antmaze" else HIERARCHY_BUDGETS
    cfg = MujocoHierarchyConfig(env=env, variants=ENV_VARIANTS[env], dco_budget=budget, **table[budget])
    return C.replace(cfg, **overrides)


def dco_preset(budget: str, seed: int, option: int):
    """The DCO option ``option`` of seed ``seed`` at ``budget``; its own seed [seed, option]."""
    from ..dco_mujoco import DCOConfig

    return DCOConfig(seed=1000 * seed + option, **DCO_BUDGETS[budget])


# --- the low-level sets ----------------------------------------------------------------------------
class OurSkills:
    """The 8 skills pi_low(. | s, delta_k) of a stored MuJoCo ERL run, run as in training."""

    def __init__(self, result: dict):
        from ..erl import load_networks

        self.domain, self.phi, self.agent = load_networks(result, num_walkers=1)
        self.domain.close()
        self.omega = self.agent.omega.numpy()

    def act(self, xy: np.ndarray, obs: np.ndarray, k: np.ndarray, values: np.ndarray,
            rng: np.random.Generator) -> np.ndarray:
        """[M, A] controls of skill k [M] at positions [M, 2] and body observations [M, o]."""
        low = torch.as_tensor(self.domain.low_features(xy, obs))
        probs = self.agent.probs_low(low, torch.as_tensor(self.omega[k]))  # [M, H, V]
        M, H, V = probs.shape
        u = rng.random((M, H, 1))
        idx = np.minimum((probs.cumsum(-1) < u).sum(-1), V - 1)
        return values[np.arange(H), idx]

    def terminates(self, xy_scaled: np.ndarray) -> np.ndarray:
        """[M, 8] bool: never (a skill runs its whole call)."""
        return np.zeros((len(xy_scaled), len(self.omega)), bool)


def stack_linears(nets: list) -> list:
    """[(W [O, in, out], b [O, 1, out]), ...] of the Linear layers of O same-shaped Sequentials."""
    layers = [[m for m in net.modules() if isinstance(m, torch.nn.Linear)] for net in nets]
    return [(torch.stack([ls[i].weight.detach().T for ls in layers]),
             torch.stack([ls[i].bias.detach()[None] for ls in layers])) for i in range(len(layers[0]))]


def stacked_forward(layers: list, x: torch.Tensor, act, last=None) -> torch.Tensor:
    """x [O, M, in] through the stacked layers: ``act`` between them, ``last`` after the last."""
    for i, (W, b) in enumerate(layers):
        x = torch.baddbmm(b, x, W)
        if i < len(layers) - 1:
            x = act(x)
    return x if last is None else last(x)


class DCOOptions:
    """8 trained :class:`~erl_lite.dco_mujoco.CoveringOption` of one seed, evaluated as one stack.

    f and the DDPG actor of all 8 options are applied to every walker at once (stacked
    weights, one batched matrix product a layer); :meth:`act` then keeps each walker's
    own option. The same numbers as the options' own ``f``, ``act`` (``tests/test_dco_mujoco.py``).
    """

    def __init__(self, options: list):
        self.options = options
        self.phi = stack_linears([o.phi for o in options])
        self.actor = stack_linears([o.actor for o in options])
        self.mean = torch.as_tensor(np.stack([o.mean for o in options]))[:, None]  # [O, 1, d]
        self.proj = torch.as_tensor(np.stack([o.sign * o.direction / o.scale for o in options]))  # [O, d]
        self.threshold = torch.as_tensor([o.threshold for o in options], dtype=torch.float32)[:, None]

    @torch.no_grad()
    def f(self, xy_scaled: np.ndarray) -> np.ndarray:
        """[M, 8] f of each option at [M, 2] scaled positions."""
        O = len(self.options)
        x = torch.as_tensor(np.asarray(xy_scaled, np.float32))[None].expand(O, -1, -1)
        v = stacked_forward(self.phi, x, tanh) - self.mean  # [O, M, d]
        return (v * self.proj[:, None]).sum(-1).T.numpy()

    @torch.no_grad()
    def terminates(self, xy_scaled: np.ndarray) -> np.ndarray:
        """[M, 8] bool: the state lies in option j's termination set."""
        return self.f(xy_scaled) <= self.threshold[:, 0].numpy()[None]

    @torch.no_grad()
    def act(self, xy, obs_full: np.ndarray, k: np.ndarray, values, rng) -> np.ndarray:
        """[M, 2] DDPG forces of option k [M] at [M, 4] observations (scaled xy, v / 5)."""
        O = len(self.options)
        x = torch.as_tensor(np.asarray(obs_full, np.float32))[None].expand(O, -1, -1)
        a = stacked_forward(self.actor, x, torch.relu, torch.tanh).numpy()  # [O, M, 2]
        return a[k, np.arange(len(k))].astype(np.float64)


class StackedPolicies(torch.nn.Module):
    """A high-level policies on [A, M, F] real inputs: logits [A, M, K] and values [A, M]."""

    def __init__(self, seeds, inp: int, num_options: int, hidden: int):
        super().__init__()
        shapes = dict(w1=(inp, hidden), w2=(hidden, hidden), w3=(hidden, num_options + 1))
        params = {k: [] for k in shapes}
        for s in seeds:  # agent a's weights from its own seed
            gen = torch.Generator().manual_seed(int(s))
            for k, (i, o) in shapes.items():
                params[k].append((torch.rand(i, o, generator=gen) * 2 - 1) / np.sqrt(i))
        for k in shapes:
            setattr(self, k, torch.nn.Parameter(torch.stack(params[k])))
        A = len(seeds)
        self.b1 = torch.nn.Parameter(torch.zeros(A, 1, hidden))
        self.b2 = torch.nn.Parameter(torch.zeros(A, 1, hidden))
        self.b3 = torch.nn.Parameter(torch.zeros(A, 1, num_options + 1))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = tanh(torch.bmm(x, self.w1) + self.b1)
        h = tanh(torch.bmm(h, self.w2) + self.b2)
        out = torch.bmm(h, self.w3) + self.b3
        return out[..., :-1], out[..., -1]


def make_walkers(env: str, num: int, erl_result: dict | None):
    """The batched stepper of ``env`` for ``num`` walkers (the ERL run's task and action scale)."""
    if env == "antmaze":
        from ..envs.antmaze import BatchedAnts, ant_task

        cfg = erl_result["config"]["config"]
        return BatchedAnts(num, ant_task(cfg["unhealthy"]), 1, cfg["action_scale"])
    from ..envs.pointmaze import BatchedPoints

    return BatchedPoints(num)


# --- the episodes and the A2C-MC update -----------------------------------------------------------
def distance_to_goal(task, xy: np.ndarray) -> np.ndarray:
    """[M] how far [M, 2] positions are from g: the distance along the corridor's centre line, or
    the straight distance to g where that is larger (the centre line ends at g, so a point in the
    dead end beyond g is 0 m along it but not at g)."""
    along = task.corridor.length - task.corridor.progress(xy)
    return np.maximum(along, np.linalg.norm(xy - task.goal_xy, axis=-1))



@one_torch_thread
def train_hierarchy(cfg: MujocoHierarchyConfig, sets: dict, erl_result: dict | None = None,
                    progress: bool = False) -> dict:
    """Train every (variant, seed) high-level agent of ``cfg`` together.

    Args:
        sets: {(base variant, seed): OurSkills | DCOOptions}.
    Returns:
        dict with ``agents`` [(variant, seed)], ``success`` and ``closest`` [A, num_batches],
        ``calls`` [A, num_batches, 8] (how often each low-level policy was called),
        ``goal_distance`` (m along the corridor from s0 to g) and ``wall_s``.
    """
    from ..envs.pointmaze import MAX_SPEED
    from tqdm.auto import tqdm

    t0 = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    agents = [(v, k) for v in cfg.variants for k in cfg.seeds]
    A, E, K, L, c = len(agents), cfg.num_episodes, 8, cfg.num_calls, cfg.call_length
    w = make_walkers(cfg.env, A * E, erl_result)
    task, scale = w.task, w.task.geometry.x_center
    corridor = task.corridor
    goal, eps = task.goal_xy, task.goal_radius
    base = [(v.replace("-random", ""), k) for v, k in agents]
    groups = {}  # (set, seed) -> walker rows
    for a, b in enumerate(base):
        groups.setdefault(b, []).extend(range(a * E, (a + 1) * E))
    groups = {b: np.array(r) for b, r in groups.items()}
    learns = np.array([not v.endswith("random") for v, _ in agents])
    net = StackedPolicies([k for _, k in agents], 2, K, cfg.hidden)
    opt = torch.optim.RMSprop(net.parameters(), lr=cfg.lr)
    success = np.zeros((A, cfg.num_batches))
    closest = np.zeros((A, cfg.num_batches))
    calls = np.zeros((A, cfg.num_batches, K))
    for b in tqdm(range(cfg.num_batches), disable=not progress, desc=f"fig8 {cfg.env}"):
        # --- collect E episodes per agent, L calls of c steps, every agent at once
        w.reset_to_s0(np.ones(A * E, bool))
        done = np.zeros(A * E, bool)
        best = np.full(A * E, distance_to_goal(task, task.s0_xy[None])[0])
        dec_x = np.zeros((A * E, L, 2), np.float32)
        dec_o = np.zeros((A * E, L), np.int64)
        dec_live = np.zeros((A * E, L), bool)
        dec_mask = np.ones((A * E, L, K), bool)
        for j in range(L):
            xs = (w.xy / scale).astype(np.float32)
            avail = np.ones((A * E, K), bool)
            for g, rows in groups.items():
                avail[rows] = ~sets[g].terminates(xs[rows])
            avail[~avail.any(-1)] = True  # nowhere to go: every option is a no-op
            with torch.no_grad():
                logits, _ = net(torch.as_tensor(xs.reshape(A, E, 2)))
            logits = logits.numpy().reshape(A * E, K).astype(np.float64)
            logits = np.where(np.repeat(learns, E)[:, None], logits, 0.0)
            logits = np.where(avail, logits, -np.inf)
            p = np.exp(logits - logits.max(-1, keepdims=True))
            p /= p.sum(-1, keepdims=True)
            o = np.minimum((p.cumsum(-1) < rng.random((A * E, 1))).sum(-1), K - 1)
            dec_x[:, j], dec_o[:, j], dec_live[:, j], dec_mask[:, j] = xs, o, ~done, avail
            held = done.copy()
            for _ in range(c):
                xy, body = w.xy, w.observation()
                xs = (xy / scale).astype(np.float32)
                full = np.concatenate([xs, np.clip(w.qvel[:, :2] / MAX_SPEED, -2, 2)], 1).astype(np.float32)
                ctrl = np.zeros((A * E, w.action_dim))
                for g, rows in groups.items():
                    held[rows] |= sets[g].terminates(xs[rows])[np.arange(len(rows)), o[rows]]
                    ctrl[rows] = sets[g].act(xy[rows], full[rows] if g[0] == "dco" else body[rows],
                                             o[rows], w.values, rng)
                ctrl[held] = 0.0
                w.step(ctrl)
                xy = w.xy
                best = np.where(done, best, np.minimum(best, distance_to_goal(task, xy)))
                reached = np.linalg.norm(xy - goal, axis=1) <= eps
                best[reached & ~done] = 0.0
                done |= reached
                held |= done
        success[:, b] = done.reshape(A, E).mean(1)
        closest[:, b] = best.reshape(A, E).mean(1)
        for a in range(A):
            calls[a, b] = np.bincount(dec_o[a * E:(a + 1) * E][dec_live[a * E:(a + 1) * E]], minlength=K)

        # --- A2C with Monte-Carlo returns: G = 1[g reached later in the episode], no discount
        logits, values = net(torch.as_tensor(dec_x.reshape(A, E * L, 2)))
        mask = torch.as_tensor(dec_mask.reshape(A, E * L, K))
        logits = logits.masked_fill(~mask, -1e9)
        logp_all = torch.log_softmax(logits, -1)
        logp = logp_all.gather(-1, torch.as_tensor(dec_o.reshape(A, E * L))[..., None])[..., 0]
        ent = -(logp_all.exp() * logp_all.masked_fill(~mask, 0.0)).sum(-1)
        G = torch.as_tensor(np.repeat(done.reshape(A, E), L, axis=1), dtype=torch.float32)
        live = torch.as_tensor(dec_live.reshape(A, E * L), dtype=torch.float32)
        adv = (G - values).detach()
        per = -(logp * adv) + cfg.value_coef * (G - values) ** 2 - cfg.entropy * ent
        per_agent = (per * live).sum(1) / live.sum(1).clamp(min=1.0)
        loss = (per_agent * torch.as_tensor(learns, dtype=torch.float32)).sum()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    w.close()
    return dict(agents=agents, success=success, closest=closest, calls=calls,
                goal_distance=float(corridor.length - corridor.progress(task.s0_xy)),
                wall_s=time.perf_counter() - t0)


# --- the stored runs ------------------------------------------------------------------------------
def stored_dir(env: str) -> Path | None:
    """``results/<env>/fig8`` of the checkout, or None outside one."""
    from ..experiments import results_dir

    root = results_dir()
    return None if root is None else root / STORED_DIR[env]


def erl_result(env: str, seed: int) -> dict:
    """The stored ERL run whose skills seed ``seed`` calls."""
    from ..experiments import stored_run

    name = STORED_ERL[env].format(seed=seed)
    run = stored_run(name)
    if run is None:
        raise FileNotFoundError(f"results/{name} is not in this checkout: Figure 8's {env} skills come from it")
    return run


def option_path(out: Path, seed: int, k: int) -> Path:
    return Path(out) / "options" / f"s{seed}-o{k}.pt"


def get_option(budget: str, seed: int, k: int, out: Path | None):
    """DCO option k of ``seed``: from ``out`` if stored with this config, else trained (and stored there)."""
    from ..dco_mujoco import CoveringOption, train_option

    cfg = dco_preset(budget, seed, k)
    path = None if out is None else option_path(out, seed, k)
    if path is not None and path.is_file():
        state = torch.load(path, weights_only=False)
        if C.same_run(state["config"], cfg):
            return CoveringOption.from_state_dict(state["option"], cfg), state["metrics"]
    res = train_option(cfg)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        torch.save(dict(config=C.to_dict(cfg), option=res["option"].state_dict(), metrics=res["metrics"]), tmp)
        tmp.replace(path)
    return res["option"], res["metrics"]


def _option_worker(item):
    budget, seed, k, out = item
    get_option(budget, seed, k, out)
    return seed, k


def get_options(budget: str, seeds, out: Path | None, processes: int = 1, progress: bool = False) -> dict:
    """{seed: (list of 8 CoveringOption, list of 8 metrics)}; missing ones trained ``processes`` at a time."""
    items = [(budget, s, k, out) for s in seeds for k in range(8)]
    if processes > 1 and out is not None:
        import multiprocessing as mp

        todo = [it for it in items if not option_path(out, it[1], it[2]).is_file()]
        with mp.get_context("spawn").Pool(processes) as pool:
            for s, k in pool.imap_unordered(_option_worker, todo):
                if progress:
                    print(f"DCO option s{s}-o{k} done", flush=True)
    res = {}
    for s in seeds:
        pairs = [get_option(budget, s, k, out) for k in range(8)]
        res[s] = ([p[0] for p in pairs], [p[1] for p in pairs])
    return res


def low_level_sets(cfg: MujocoHierarchyConfig, out: Path | None, processes: int = 1,
                   progress: bool = False) -> tuple[dict, dict, dict]:
    """({(set, seed): low-level set}, {seed: DCO option metrics}, {seed: ERL result})."""
    sets, dco_metrics, erl = {}, {}, {}
    for k in cfg.seeds:
        erl[k] = erl_result(cfg.env, k)
        if "ours" in cfg.variants:
            sets["ours", k] = OurSkills(erl[k])
    if "dco" in cfg.variants:
        for k, (opts, metrics) in get_options(cfg.dco_budget, cfg.seeds, out, processes, progress).items():
            sets["dco", k] = DCOOptions(opts)
            dco_metrics[k] = metrics
    return sets, dco_metrics, erl


def measure_sets(cfg: MujocoHierarchyConfig, sets: dict, num_starts: int = 16, seed: int = 0) -> dict:
    """How each set moves, from s0 and ``num_starts - 1`` uniform starts at rest, one call each.

    ours: the cosine between the displacement of phi and the skill's direction after c steps (the
    ERL run's skill length) and after the call; dco: the fraction of calls where f went down and
    the fraction ending in the option's termination set, and the fractions of the 8 options whose
    termination set holds g and s0. Both: the mean distance travelled (m).
    Returns {set: {seed: {...}}} and, for the pictures, ``trajectories`` of seed ``cfg.seeds[0]``.
    """
    from ..envs.pointmaze import MAX_SPEED

    rng = np.random.default_rng(seed)
    out = {}
    for (name, k), low in sets.items():
        if cfg.env == "antmaze" and k != cfg.seeds[0]:
            continue  # every AntMaze seed calls the skills of the one stored run
        erl = erl_result(cfg.env, k) if name == "ours" else None
        w = make_walkers(cfg.env, num_starts * 8, erl)
        scale = w.task.geometry.x_center
        starts = w.task.sample_free_xy(num_starts, rng)
        starts[0] = w.task.s0_xy  # the first start is s0 (the pictures' first)
        for i, xy in enumerate(np.repeat(starts, 8, 0)):
            w.set_state(i, *w.uniform_pose(xy, rng))
        which = np.tile(np.arange(8), num_starts)
        T = cfg.call_length
        traj = np.empty((num_starts * 8, T + 1, 2))
        traj[:, 0] = w.xy
        held = np.zeros(len(which), bool)
        for t in range(T):
            xy = w.xy
            xs = (xy / scale).astype(np.float32)
            full = np.concatenate([xs, w.qvel[:, :2] / MAX_SPEED], 1).astype(np.float32)
            held |= low.terminates(xs)[np.arange(len(which)), which]
            ctrl = low.act(xy, full if name == "dco" else w.observation(), which, w.values, rng)
            ctrl[held] = 0.0
            w.step(ctrl)
            traj[:, t + 1] = w.xy
        w.close()
        travelled = float(np.linalg.norm(traj[:, -1] - traj[:, 0], axis=1).mean())
        if name == "ours":
            c = min(erl["config"]["config"]["skill_length"], T)
            with torch.no_grad():
                ph = [low.phi(torch.as_tensor((traj[:, t] / scale).astype(np.float32))).numpy()
                      for t in (0, c, T)]
            cos = {}
            for tag, p in (("cosine_c", ph[1]), ("cosine_call", ph[2])):
                d = p - ph[0]
                cos[tag] = float(((d * low.omega[which]).sum(1)
                                  / np.linalg.norm(d, axis=1).clip(1e-9)).mean())
            row = dict(**cos, skill_length=c, travelled_m=travelled)
        else:
            f0 = np.stack([low.options[j].f(traj[i, 0] / scale) for i, j in enumerate(which)])
            f1 = np.stack([low.options[j].f(traj[i, -1] / scale) for i, j in enumerate(which)])
            ends = (w.task.goal_xy, w.task.s0_xy)
            at_g, at_s0 = (low.terminates((np.asarray(p) / scale)[None].astype(np.float32))[0] for p in ends)
            row = dict(f_decreased=float((f1 < f0).mean()), ends_in_termination=float(held.mean()),
                       travelled_m=travelled, goal_in_termination=float(at_g.mean()),
                       s0_in_termination=float(at_s0.mean()))
        out.setdefault(name, {})[k] = row
        if k == cfg.seeds[0]:
            out.setdefault("trajectories", {})[name] = traj.reshape(num_starts, 8, T + 1, 2)
    return out


def run_file(out: Path, seed: int) -> Path:
    return Path(out) / f"curves-s{seed}.json"


def seed_config(cfg: MujocoHierarchyConfig, seed: int) -> MujocoHierarchyConfig:
    """The agents of one high-level seed: they train alone, their episodes drawn from that seed."""
    return C.replace(cfg, seeds=(seed,), seed=seed)


def _load_seed(cfg: MujocoHierarchyConfig, seed: int, roots) -> dict | None:
    for root in roots:
        if root is not None and run_file(root, seed).is_file():
            data = json.loads(run_file(root, seed).read_text())
            if C.same_run(data["config"], seed_config(cfg, seed)):
                return data
    return None


def train_seed(cfg: MujocoHierarchyConfig, seed: int, out: Path | None, progress: bool = False) -> dict:
    """Seed ``seed``'s agents (every variant): trained, and stored in ``out`` when given."""
    scfg = seed_config(cfg, seed)
    sets, dco_metrics, erl = low_level_sets(scfg, out, 1, False)
    res = train_hierarchy(scfg, sets, erl[seed], progress)
    data = dict(config=C.to_dict(scfg), agents=[list(a) for a in res["agents"]],
                success=res["success"].tolist(), closest=res["closest"].tolist(), calls=res["calls"].tolist(),
                goal_distance=res["goal_distance"], wall_s=res["wall_s"],
                dco_metrics={str(k): v for k, v in dco_metrics.items()})
    if out is not None:
        from ..runs import write_json

        write_json(run_file(out, seed), data)
    return data


def _seed_worker(item):
    cfg, seed, out = item
    train_seed(cfg, seed, out)
    return seed


def get_mujoco_hierarchy(env: str = "pointmaze", budget: str | None = None, out: str | Path | None = None,
                         processes: int = 1, progress: bool = False, **overrides) -> dict:
    """Figure 8's curves in ``env`` at ``budget``, one high-level seed at a time.

    Each seed's agents are read from ``out`` or the stored ``results/<env>/fig8`` if there
    with this config (``curves-s<k>.json``), else trained (into ``out`` when given, the DCO
    options first, ``processes`` at a time). The low-level sets are then measured
    (:func:`measure_sets`; ``measures.json`` and ``trajectories.npz`` in ``out``).

    Returns:
        ``agents`` [(variant, seed)], ``success``, ``closest`` [A, num_batches], ``calls``,
        ``goal_distance``, ``wall_s`` (summed over seeds), ``config``, ``measures``,
        ``trajectories`` ({set: [S, 8, T+1, 2]}) and ``dco_metrics`` ({seed: [8 dicts]}).
    """
    budget = C.get_budget(budget)
    cfg = hierarchy_preset(env, budget, **overrides)
    out = None if out is None else Path(out)
    roots = (out, stored_dir(env))
    runs = {k: _load_seed(cfg, k, roots) for k in cfg.seeds}
    missing = [k for k, r in runs.items() if r is None]
    if missing and "dco" in cfg.variants and out is not None:
        get_options(cfg.dco_budget, missing, out, processes, progress)
    if missing and processes > 1 and out is not None:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(min(processes, len(missing))) as pool:
            for k in pool.imap_unordered(_seed_worker, [(cfg, k, out) for k in missing]):
                if progress:
                    print(f"high-level seed {k} done", flush=True)
        runs = {k: _load_seed(cfg, k, roots) for k in cfg.seeds}
    else:
        for k in missing:
            runs[k] = train_seed(cfg, k, out, progress)
    data = dict(config=C.to_dict(cfg), agents=[a for k in cfg.seeds for a in runs[k]["agents"]],
                goal_distance=runs[cfg.seeds[0]]["goal_distance"],
                wall_s=float(sum(r["wall_s"] for r in runs.values())),
                dco_metrics={k2: v for r in runs.values() for k2, v in r["dco_metrics"].items()},
                **{key: [row for k in cfg.seeds for row in runs[k][key]] for key in ("success", "closest", "calls")})
    # --- the low-level sets, measured (stored beside the curves)
    measures = None
    for root in roots:
        if root is not None and (root / "measures.json").is_file():
            m = json.loads((root / "measures.json").read_text())
            if C.same_run(m["config"], cfg):
                measures, mroot = m, root
                break
    if measures is None:
        sets, _, _ = low_level_sets(cfg, out, 1, False)
        t0 = time.perf_counter()
        measured = measure_sets(cfg, sets)
        traj = measured.pop("trajectories")
        measures = dict(config=C.to_dict(cfg), measures=measured, measure_s=time.perf_counter() - t0)
        if out is not None:
            from ..runs import write_json

            np.savez_compressed(out / "trajectories.npz", **{k: v.astype(np.float32) for k, v in traj.items()})
            write_json(out / "measures.json", measures)
            mroot = out
        else:
            mroot = None
    result = from_json(data, mroot)
    result.update(measures=measures["measures"], L=cfg.num_calls, c=cfg.call_length)
    if mroot is None:
        result["trajectories"] = traj
    return result


def from_json(data: dict, root: Path | None) -> dict:
    cfg = MujocoHierarchyConfig(**{k: tuple(v) if isinstance(v, list) else v
                                   for k, v in data["config"].items() if k != "type"})
    out = dict(data, config=cfg, agents=[tuple(a) for a in data["agents"]],
               success=np.array(data["success"]), closest=np.array(data["closest"]),
               calls=np.array(data["calls"]))
    if root is not None and (Path(root) / "trajectories.npz").is_file():
        with np.load(Path(root) / "trajectories.npz") as z:
            out["trajectories"] = {k: z[k] for k in z.files}
    return out


def skills_source(env: str, budget: str | None = None) -> dict:
    """{high-level seed: "results/<run> at update <u>"}: the stored ERL run whose skills each seed calls
    and the update its networks are at now (the AntMaze run goes on between sessions)."""
    from ..experiments import results_dir

    out = {}
    for seed in hierarchy_preset(env, C.get_budget(budget)).seeds:
        name = STORED_ERL[env].format(seed=seed)
        hist = None if results_dir() is None else results_dir() / name / "history.json"
        update = json.loads(hist.read_text())[-1]["update"] if hist is not None and hist.is_file() else None
        out[str(seed)] = f"results/{name} at update {update}"
    return out


def run_cli(env: str, budget: str | None, out: str | Path, processes: int, command: str) -> dict:
    """Train what is missing of ``env``'s Figure 8 runs into ``out`` (finished options are kept), appending
    a segment to ``out/provenance.json``: command, git commit, machine, start, wall time, status."""
    from datetime import datetime, timezone

    from ..provenance import git_commit, machine
    from ..runs import write_json

    budget = C.get_budget(budget)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    prov_path = out / "provenance.json"
    segments = json.loads(prov_path.read_text())["segments"] if prov_path.is_file() else []
    commit, dirty = git_commit()
    segment = dict(command=command, budget=budget, git_commit=commit, uncommitted_package_changes=dirty,
                   machine=machine(), processes=processes, skills=skills_source(env, budget),
                   started_utc=datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"), status="running")
    t0 = time.perf_counter()

    def write(status: str) -> None:
        segment.update(status=status, wall_s=time.perf_counter() - t0)
        write_json(prov_path, dict(segments=[*segments, segment], continue_with=command,
                                   note="run continue_with from the repository root to train what is missing "
                                        "(finished DCO options are kept)"))

    write("running")
    try:
        result = get_mujoco_hierarchy(env, budget, out, processes, progress=True)
    except BaseException as err:
        write(f"stopped: {type(err).__name__}")
        raise
    write("finished")
    return result


# --- verdicts -------------------------------------------------------------------------------------
def verdicts(results: dict, fraction: float = 0.1) -> list[dict]:
    """Per maze, the checks of the gridworld panels (:func:`erl_lite.evaluate.hierarchy.verdicts`):
    ``ours_reaches`` (ours' mean final success >= 0.5) and ``dco_fails`` (DCO's < 0.5 and at least
    0.25 below ours; None where DCO was not run), with the floors' values beside them."""
    rows = []
    for e, res in results.items():
        vals = {v: float(final_values(res, v, "success", fraction).mean()) for v in res["config"].variants}
        near = {v: float(final_values(res, v, "closest", fraction).mean()) for v in res["config"].variants}
        row = dict(env=e, **{f"{v.replace('-', '_')}_success": x for v, x in vals.items()},
                   **{f"{v.replace('-', '_')}_closest": x for v, x in near.items()},
                   ours_reaches=vals["ours"] >= 0.5,
                   dco_fails=(vals["dco"] < 0.5 and vals["ours"] - vals["dco"] >= 0.25) if "dco" in vals else None)
        rows.append(row)
    return rows
