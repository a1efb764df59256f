"""Experiment configurations and the three budgets.

The budget (``smoke``, ``book``, ``paper``) is read in one place,
:func:`get_budget`, from the ``ERL_BUDGET`` environment variable (default
``book``) unless a call names one. Configs are frozen dataclasses whose
defaults are the paper's Appendix B values; :func:`erl_preset` fills in the
per-maze values (Appendix B.1.1) and the budget's training length.
Everything a budget sets (training lengths, seeds, walkers) is a dict keyed by
budget in the section "Budgets" below, one dict per quantity; the presets here,
:mod:`erl_lite.skills`, :mod:`erl_lite.coverage` and :mod:`erl_lite.evaluate`
read it from there.

A config checks itself on construction, so a negative probability, ``c < 1``
or an unknown key is an error with the field's name, never a silent run.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field, fields

BUDGETS = ("smoke", "book", "paper")
DEFAULT_BUDGET = "book"


def get_budget(name: str | None = None) -> str:
    """The budget to use: ``name`` if given, else ``$ERL_BUDGET``, else ``"book"``."""
    budget = name if name is not None else os.environ.get("ERL_BUDGET", DEFAULT_BUDGET)
    budget = budget.strip().lower()
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}; known budgets: {', '.join(BUDGETS)} (set ERL_BUDGET or pass budget=)")
    return budget


# --- Budgets: every quantity that depends on the budget, one dict per quantity -------------------
# The presets below and the modules named in each comment read their budget's value from here.

# Updates of Algorithm 1 on the gridworlds (paper: 700 epochs x 10 updates); erl_preset.
BUDGET_UPDATES = {"smoke": 4, "book": 4000, "paper": 7000}
# Exceptions per budget and maze, read before BUDGET_UPDATES (the MuJoCo mazes have no other entry).
# Book: the paper's mazes train as long as the book's verdicts need. A run of u updates is the first u of a
# longer one, so long runs give every shorter budget's result. U-maze: benchmarks/book_length.py
# (results/book_length) on the book's seeds 0-4: every verdict as at 4000 from 2400 on, every seed at
# dynamics rank 1.00 from 2800: 2800. T-maze and 4-rooms: the paper's 7000. The verdict-stability study
# (benchmarks/verdict_stability.py, results/stability: seeds 0-9 for 7000 updates, native kernels) found
# 8 of 10 seeds ordering the T-maze (rank >= 0.9) at the earlier 6000 and 9 of 10 at 7000, and 3 of 10
# ordering 4-rooms at the earlier 3200 and 9 of 10 at 7000; both rates decided from 6200 on. AntMaze book
# budget: one update at N = 32, K = 500 is 16000 control steps (80000 MuJoCo steps), ~5-10 s. MuJoCo
# paper: Appendix B.2's 1000 x 10.
BUDGET_UPDATES_BY_MAZE = {
    "smoke": {"antmaze": 2, "pointmaze": 2},
    "book": {"umaze": 2800, "tmaze": 7000, "fourrooms": 7000, "antmaze": 8, "pointmaze": 800},
    "paper": {"antmaze": 10000, "pointmaze": 10000},
}
# A maze of one's own (a layout file) trains at least LAYOUT_UPDATES_PER_STEP x its furthest BFS distance
# from s0 at the book and paper budgets (erl_preset): on 1-wide snake corridors of 50 to 400 steps
# (benchmarks/updates_to_rank.py, results/scaling, seeds 0 and 1) the dynamics rank reached 0.95 and
# stayed there after 16 to 46 updates per step of distance, in 9 of 10 runs within 50 per step; the
# tenth (300 steps, seed 0) ended at 0.66 after 15,000. BUDGET_UPDATES alone (4000) leaves a
# 174-step corridor at rank 0.54.
LAYOUT_UPDATES_PER_STEP = 50
# Lap-rep's gradient updates per budget (laprep_preset): at the book budget it converges by ~1000
# updates under the uniform prior (alignment 0.998 from 1000 to 4000), so 2000 suffice and the book's
# 45 runs cost half.
LAPREP_BUDGET_UPDATES = {"smoke": 4, "book": 2000, "paper": 7000}
# ALLO's gradient updates per budget (allo_preset); paper: the 80,000 of Gomez et al. (2024). Book: the
# shortest run that met both targets (mean cosine >= 0.95 over d = 10, >= 0.98 for e1 and e2) on the
# three mazes, seeds 0-2, uniform prior: 6000 (at 5000 the T-maze's seed 2 ends at 0.977 on e2, at
# 4000 the 4-rooms at 0.944 and 0.949); 17-24 s of one core a run.
ALLO_BUDGET_UPDATES = {"smoke": 4, "book": 6000, "paper": 80000}
# Smoke only: fewer snapshots and a row of history per update, so that a tiny run fills every file.
SMOKE_LOGGING = dict(num_snapshots=2, log_every=1)
# Smoke only, MuJoCo mazes: a few walkers for a few steps, to run the whole pipeline in seconds (not a
# training setting); mujoco_preset, and deviations names MUJOCO_SMOKE_REASON for these fields.
# (PPO, the ant's skill update: 2 passes of 2 minibatches over a smoke batch of 4 x 20 steps, not 10 of 32)
MUJOCO_SMOKE = dict(SMOKE_LOGGING, num_walkers=4, horizon=20, skill_length=10, grid_spacing=1.0,
                    ppo_epochs=2, ppo_minibatches=2)
MUJOCO_SMOKE_REASON = "smoke budget: a tiny run of the whole pipeline (not a training setting)"
# Updates of skills.train_skills on a fixed phi (chapters 3 and 4): the chapters' skill runs take seconds.
SKILL_UPDATES = {"smoke": 5, "book": 400, "paper": 2000}
# Walkers, longest walk and batches of the random-walk coverage experiment (coverage.coverage_settings).
COVERAGE_BUDGETS = {
    "smoke": dict(num_walkers=16, max_length=128, num_batches=20),
    "book": dict(num_walkers=256, max_length=8192, num_batches=400),
    "paper": dict(num_walkers=1024, max_length=32768, num_batches=2000),
}
# Training batches of 80 episodes of an evaluation agent (evaluate.task.eval_preset).
EVAL_BUDGET_BATCHES = {"smoke": 3, "book": 300, "paper": 1000}
# Seeds of the representation and of the evaluation agent (evaluate.protocol.get_curves; the paper: 5 runs).
EVAL_BUDGET_SEEDS = {"smoke": 2, "book": 5, "paper": 5}
# Training batches (updates) of the reward-shaping agents on the gridworlds (evaluate.shaping, Figure 7);
# seeds as above.
SHAPING_BUDGET_BATCHES = {"smoke": 3, "book": 400, "paper": 1000}
# Figure 8 (evaluate.hierarchy): batches of 8 episodes of the high-level policy, and the transitions
# of each DCO option's own uniform-prior data set (the paper: 500,000).
HIERARCHY_BUDGET_BATCHES = {"smoke": 3, "book": 250, "paper": 1000}
DCO_BUDGET_SAMPLES = {"smoke": 20_000, "book": 500_000, "paper": 500_000}


@dataclass(frozen=True)
class ERLConfig:
    """Algorithm 1 (Exploration-driven representation learning), Appendix B.1."""

    env: str = "umaze"
    """maze name (umaze, tmaze, fourrooms, or pointmaze, antmaze with MujocoERLConfig), or an ASCII layout file"""
    prior: str = "nonuniform"
    """start-state prior: nonuniform (s0 and p_reset) or uniform"""
    p_reset: float = 0.3
    """probability that a walker is sent back to s0 before a batch (Algorithm 1, line 5)"""
    p_rw: float = 0.4
    """probability that a batch is a random walk rather than skills (Algorithm 1, line 7)"""
    horizon: int = 90
    """K: steps per batch, about the BFS distance from s0 to the furthest state"""
    skill_length: int = 30
    """c: steps of one skill; a batch holds L = ceil(K / c) skills"""
    num_walkers: int = 32
    """N: trajectories collected per update"""
    dim: int = 2
    """d: dimension of the representation"""
    hidden: int = 128
    """width of the two hidden tanh layers of every network"""
    num_directions: int = 8
    """|Omega|: unit directions the high-level policy chooses from"""
    beta: float = 0.2
    """weight of the repulsive term of eq. (4)"""
    boredom_weight: float = 2.0
    """beta': weight of the boredom term eq. (5) in eq. (6); 0 gives the ablation of Appendix A"""
    # Departure: with the l2 steps of eq. (5), beta' = 2 and c = 30 the boredom gradient on the scale
    # of phi (a constant, the term is 1-homogeneous) beats the bounded repulsion of eq. (4) and phi
    # collapses (spread ~1e-4); squared steps vanish with the scale and leave a finite equilibrium.
    boredom_norm: str = "sq"
    """eq. (5) step length: sq (squared, default) or l2 (as written in the paper)"""
    # Departure: with squared steps summed over c steps, beta' = 2 makes the boredom term ~100x the
    # attractive term of eq. (4); phi shrinks to a spread ~1 and stays folded (U-maze rank 0.41 at
    # 4000 updates); 0.1 (beta' = 0.2) measured best (U-maze rank 1.00).
    boredom_scale: float = 0.1
    """factor on beta' (boredom_weight) in eq. (6) (paper: 1): the boredom weight used is boredom_weight * boredom_scale"""
    lr: float = 1e-3
    """RMSprop learning rate of every network"""
    entropy_hi: float = 0.3
    """entropy coefficient of pi_hi"""
    entropy_low: float = 0.1
    """entropy coefficient of pi_low"""
    # Departure: eq. (3) is a distance in phi, a few units at most, against an entropy bonus of
    # 0.3 * ln 8; at factor 1 pi_hi stays uniform (entropy 2.06 of 2.08 after 2000 updates).
    hi_reward_scale: float = 3.0
    """factor on the pi_hi return eq. (3) (paper: 1)"""
    value_coef: float = 0.5
    """weight of the baselines' squared error in the A2C loss (not given in the paper)"""
    num_updates: int = 7000
    """updates of Algorithm 1 (paper: 700 epochs x 10 updates)"""
    num_snapshots: int = 10
    """embeddings saved at regular points of training, for the progression figures"""
    log_every: int = 50
    """updates between two rows of the training history"""
    seed: int = 0
    """seed of every random generator of the run"""

    def __post_init__(self):
        check_choice(self, "prior", ("uniform", "nonuniform"))
        check_choice(self, "boredom_norm", ("l2", "sq"))
        for name in ("p_reset", "p_rw"):
            check_probability(self, name)
        if self.p_reset == 0.0:
            raise ValueError("p_reset must be > 0 (the paper keeps the two priors distinct)")
        for name in ("horizon", "skill_length", "num_walkers", "dim", "hidden",
                     "num_directions", "num_updates", "num_snapshots", "log_every"):
            check_positive_int(self, name)
        if self.skill_length > self.horizon:
            raise ValueError(f"skill_length (c={self.skill_length}) must be <= horizon (K={self.horizon})")
        for name in ("beta", "boredom_weight", "lr", "entropy_hi", "entropy_low",
                     "hi_reward_scale", "value_coef", "boredom_scale"):
            check_non_negative(self, name)
        if self.lr == 0:
            raise ValueError("lr must be > 0")

    @property
    def num_skills(self) -> int:
        """L = ceil(K / c): skills per high-level trajectory."""
        return math.ceil(self.horizon / self.skill_length)


@dataclass(frozen=True)
class RandomWalkConfig:
    """What Lap-rep and ALLO share: the online random-walk data, the network and Adam, the run's length.

    The defaults are Lap-rep's (Wu et al., 2019); :class:`LapRepConfig` and :class:`AlloConfig`
    add their objective's fields.
    """

    env: str = "umaze"
    """maze name or layout file"""
    prior: str = "nonuniform"
    """start-state prior: nonuniform (s0 and p_reset) or uniform"""
    p_reset: float = 0.3
    """probability of a reset to s0 before a batch (non-uniform prior)"""
    horizon: int = 90
    """K: random-walk steps per batch"""
    num_walkers: int = 32
    """N: walkers per batch"""
    dim: int = 2
    """d: dimension of the representation"""
    hidden: int = 128
    """width of the two hidden tanh layers"""
    lr: float = 1e-3
    """Adam learning rate (Wu et al., 2019)"""
    batch_size: int = 128
    """(u, v) pairs and (x, y) pairs per update (Wu et al., 2019: 128)"""
    # Lap-rep: discount 0 (plain transitions) reached alignment 0.25 with beta = 0.05, 0.5 reached
    # 0.87, 0.9 (Wu et al.'s value) 0.998: the lag multiplies the eigen-gaps by about E[k].
    discount: float = 0.9
    """lambda of Wu et al. (2019): the lag k >= 1 between u and v has p(k) ∝ discount^(k-1)"""
    buffer_batches: int = 10
    """replay buffer: the most recent batches of N walks that pairs are drawn from"""
    num_updates: int = 7000
    """gradient updates, one per collected batch"""
    num_snapshots: int = 10
    """embeddings saved at regular points of training"""
    log_every: int = 50
    """updates between two rows of the training history"""
    seed: int = 0
    """seed of every random generator of the run"""

    def __post_init__(self):
        check_choice(self, "prior", ("uniform", "nonuniform"))
        check_probability(self, "p_reset")
        if self.p_reset == 0.0:
            raise ValueError("p_reset must be > 0 (the paper keeps the two priors distinct)")
        check_probability(self, "discount")
        for name in ("horizon", "num_walkers", "dim", "hidden", "num_updates",
                     "num_snapshots", "log_every", "batch_size", "buffer_batches"):
            check_positive_int(self, name)
        check_non_negative(self, "lr")


@dataclass(frozen=True)
class LapRepConfig(RandomWalkConfig):
    """The Laplacian representation of Wu et al. (2019), learned online from random walks."""

    # beta = 5 (prototype's value) reached alignment 0.07 on the U-maze (uniform prior, 4000
    # updates), 0.5 reached 0.77, 0.05 reached 0.998 (converged by ~1000 updates), 0.005 was
    # unstable (0.83): the penalty's minibatch-gradient noise grows with beta and drowns the
    # attractive signal (the maze's eigen-gaps are ~1e-3); see laprep.py.
    beta: float = 0.05
    """weight of the orthonormality penalty"""

    def __post_init__(self):
        super().__post_init__()
        check_non_negative(self, "beta")


@dataclass(frozen=True)
class AlloConfig(RandomWalkConfig):
    """ALLO (Gomez, Bowling & Machado, 2024) learned online from the random walks of Lap-rep.

    The defaults are the ALLO paper's and its authors' code's (``src/hyperparam/al.yaml``
    of tarod13/laplacian_dual_dynamics) but for :data:`DEPARTURES`; the data fields
    (prior, p_reset, K, N, buffer, lag) are Lap-rep's, so both learn from the same walks.
    """

    dim: int = 10
    """d: non-constant eigenvectors learned; the network has d + 1 outputs, the first the constant one
    (the ALLO paper's d = 11 counts it)"""
    batch_size: int = 1024
    """(u, v) pairs and (x, y) states per update"""
    num_updates: int = 80000
    """gradient updates, one per collected batch"""
    # Departure: the barrier's minibatch-gradient noise grows with b and drowns the weak pull of the
    # mazes' tiny eigen-gaps (as Lap-rep's beta). d = 10, 6000 updates, seed 0, constant step: b = 2
    # (the ALLO paper's) reached mean cosine 0.70 (4-rooms), 0.93 (U-maze), 0.95 (T-maze, e1 and e2 at
    # 0.92 and 0.91); b = 0.5 reached 0.955, 0.985, 0.988; see allo.py.
    barrier: float = 0.5
    """b: initial barrier coefficient"""
    barrier_rate: float = 0.01
    """alpha_barrier: b grows by this times the mean positive quadratic constraint error, each update"""
    max_barrier: float = 10000.0
    """b is clipped to [0, max_barrier]"""
    dual_lr: float = 1e-4
    """step size of the duals' gradient ascent"""
    max_dual: float = 100.0
    """the duals are clipped to [-max_dual, max_dual]"""
    quadratic_error_rate: float = 0.1
    """rate of the moving average of the quadratic constraint errors that b grows with"""
    # Departure: with a constant rate Adam's steps keep the features jittering, and where eigenvalues
    # are close (4-rooms: lambda_8 and lambda_9 1.6 % apart) they drift out of order again: 4-rooms,
    # d = 10, b = 0.5, seeds 0-2 reached mean cosine 0.96-0.97 by 5000 updates and fell to 0.77-0.92
    # at 10,000; annealed over the second half, 6000 updates end at 0.97-0.99 (see allo.py).
    anneal: float = 0.5
    """fraction of the updates, at the end, over which every step size (Adam's rate, the duals' step and
    b's growth) falls linearly to 0 (ALLO: 0, constant)"""

    def __post_init__(self):
        super().__post_init__()
        for name in ("quadratic_error_rate", "anneal"):
            check_probability(self, name)
        for name in ("barrier", "barrier_rate", "max_barrier", "dual_lr", "max_dual"):
            check_non_negative(self, name)
        if self.lr == 0:
            raise ValueError("lr must be > 0")


# Appendix B.1.1, per maze.
MAZE_PRESETS = {
    "umaze": dict(p_reset=0.3, p_rw=0.4, horizon=90, skill_length=30, num_walkers=32),
    "tmaze": dict(p_reset=0.2, p_rw=0.4, horizon=40, skill_length=20, num_walkers=48),
    "fourrooms": dict(p_reset=0.25, p_rw=0.5, horizon=60, skill_length=20, num_walkers=32),
}
# Departure: the batch horizon K is twice Appendix B.1.1's (L = K / c doubles, c stays). With the
# paper's K the walkers stop at the corner of the explored region furthest in phi from s0 (U-maze:
# the second corner, 62 of 89 steps, seeds 1 and 2 at rank 0.90 and 0.78 after 4000 updates;
# 4-rooms: the far corner of room 2, rank 0.37 and 0.48); with 2K every seed we ran reached
# the far end (U-maze rank 0.999, 4-rooms 0.99). Measured in the book's boredom chapter.
HORIZON_FACTOR = 2


def layout_preset(furthest: int) -> dict:
    """Preset for a maze of our own, from its furthest BFS distance from s0 (any distance >= 0).

    K is the distance rounded to tens (at least 10), as the paper's K is about the furthest
    distance; c is 20 below K = 90 and 30 from there (the T-maze's and the U-maze's), but never
    more than K (a 2 x 3 room: K = 10, c = 10), so that the preset, and :func:`paper_config`,
    which keeps this K, are valid configs for every layout.
    """
    horizon = max(10, int(round(furthest / 10.0)) * 10)
    return dict(p_reset=0.25, p_rw=0.5, horizon=horizon, skill_length=min(horizon, 20 if horizon < 90 else 30),
                num_walkers=32)


def erl_preset(env: str = "umaze", budget: str | None = None, **overrides) -> ERLConfig:
    """Our default config for ``env`` at ``budget`` (the paper's, but for :data:`DEPARTURES`), with ``overrides``."""
    if env in MUJOCO_ENVS:
        return mujoco_preset(env, budget, **overrides)
    budget = get_budget(budget)
    furthest = None if env in MAZE_PRESETS else _furthest(env)  # a layout file's size sets its defaults
    base = _paper_maze_preset(env, furthest)
    updates = BUDGET_UPDATES_BY_MAZE.get(budget, {}).get(env, BUDGET_UPDATES[budget])
    if furthest is not None and budget != "smoke":
        updates = max(updates, LAYOUT_UPDATES_PER_STEP * furthest)
    base.update(env=env, num_updates=updates, horizon=HORIZON_FACTOR * base["horizon"])
    if budget == "smoke":
        base.update(SMOKE_LOGGING)
    return replace(ERLConfig(**base), **overrides)


def _paper_maze_preset(env: str, furthest: int | None = None) -> dict:
    """Appendix B.1.1's p_reset, p_rw, K, c, N for a built-in maze, else :func:`layout_preset` of the
    layout's furthest BFS distance from s0 (``furthest``, computed here if not given)."""
    if env in MAZE_PRESETS:
        return dict(MAZE_PRESETS[env])
    return layout_preset(_furthest(env) if furthest is None else furthest)


def replace(cfg, **overrides):
    """``dataclasses.replace`` that names the valid keys when a key is unknown."""
    names = {f.name for f in fields(cfg)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ValueError(f"unknown config key(s) {', '.join(unknown)} for {type(cfg).__name__}; "
                         f"valid keys: {', '.join(sorted(names))}")
    return dataclasses.replace(cfg, **overrides)


def parse_overrides(cfg, items: list[str]) -> dict:
    """Parse ``["key=value", ...]`` into typed overrides for ``cfg`` (unknown keys are errors)."""
    types = {f.name: f.type for f in fields(cfg)}
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"bad --set {item!r}: expected key=value")
        key, raw = item.split("=", 1)
        key = key.strip()
        if key not in types:
            raise ValueError(f"unknown config key {key!r}; valid keys: {', '.join(sorted(types))}")
        default = getattr(cfg, key)
        try:
            if isinstance(default, bool):
                value = raw.strip().lower() in ("1", "true", "yes")
            elif isinstance(default, int):
                value = int(raw)
            elif isinstance(default, float):
                value = float(raw)
            else:
                value = raw
        except ValueError:
            raise ValueError(f"bad value for {key}: {raw!r} is not a {type(default).__name__}") from None
        out[key] = value
    return out


def to_dict(cfg) -> dict:
    """The config as a plain dict (JSON-ready), with its type name."""
    return {"type": type(cfg).__name__, **dataclasses.asdict(cfg)}


# Fields added after runs were stored and checkpointed: at these values a field is left out of a
# config's identity (its run-store hash, a checkpoint's check), so those runs still match.
LATER_FIELDS = {"representation": "learned", "low_update": "a2c", "ppo_epochs": 10, "ppo_minibatches": 32,
                "ppo_clip": 0.2, "ppo_lr": 3e-4, "low_gamma": 0.99, "gae_lambda": 0.95, "obs_norm": False,
                "maze": "pointmaze", "torque_scale": 1.0}


# Fields that only the PPO update of the skills reads (erl_lite.ppo): not part of an A2C run's identity.
PPO_FIELDS = ("ppo_epochs", "ppo_minibatches", "ppo_clip", "ppo_lr", "low_gamma", "gae_lambda")


def identity(config) -> dict:
    """A config (or its :func:`to_dict`) as a dict without the :data:`LATER_FIELDS` at their
    original value, and without the :data:`PPO_FIELDS` unless ``low_update`` is ``"ppo"``: two
    configs are the same run if and only if their identities are equal."""
    d = config if isinstance(config, dict) else to_dict(config)
    unread = () if d.get("low_update", LATER_FIELDS["low_update"]) == "ppo" else PPO_FIELDS
    return {k: v for k, v in d.items()
            if k not in unread and not (k in LATER_FIELDS and v == LATER_FIELDS[k])}


def same_run(stored: dict, cfg) -> bool:
    """Whether ``stored`` (a config read back from a run's JSON or a checkpoint) is a run of ``cfg``
    (a config or its :func:`to_dict`): their :func:`identity` is the same, both sides as JSON gives
    them back (tuples as lists)."""
    wanted = cfg if isinstance(cfg, dict) else to_dict(cfg)
    return identity(json.loads(json.dumps(stored))) == identity(json.loads(json.dumps(wanted)))


def _furthest(env: str) -> int:
    from .envs.gridworld import GridWorld

    grid = GridWorld.from_file(env)
    return int(grid.distances(grid.start).max())


def check_choice(cfg, name, choices):
    if getattr(cfg, name) not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}, got {getattr(cfg, name)!r}")


def check_probability(cfg, name):
    value = getattr(cfg, name)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} is a probability and must be in [0, 1], got {value}")


def check_positive_int(cfg, name):
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")


def check_non_negative(cfg, name):
    value = getattr(cfg, name)
    if not value >= 0:  # also rejects NaN
        raise ValueError(f"{name} must be >= 0, got {value}")


def laprep_preset(env: str = "umaze", budget: str | None = None, **overrides) -> LapRepConfig:
    """Lap-rep in the same per-maze setting as ERL (p_reset, K, N of Appendix B.1.1) at ``budget``."""
    return _random_walk_preset(LapRepConfig, LAPREP_BUDGET_UPDATES, env, budget, overrides)


def allo_preset(env: str = "umaze", budget: str | None = None, **overrides) -> AlloConfig:
    """ALLO on Lap-rep's random walks (p_reset, K, N of Appendix B.1.1) at ``budget``."""
    return _random_walk_preset(AlloConfig, ALLO_BUDGET_UPDATES, env, budget, overrides)


def _random_walk_preset(config_type, budget_updates: dict, env: str, budget: str | None, overrides: dict):
    """A random-walk baseline's config: ERL's per-maze p_reset, K, N and the budget's updates."""
    budget = get_budget(budget)
    base = dict(MAZE_PRESETS[env]) if env in MAZE_PRESETS else layout_preset(_furthest(env))
    base = {k: v for k, v in base.items() if k in ("p_reset", "horizon", "num_walkers")}
    base.update(env=env, num_updates=budget_updates[budget])
    if budget == "smoke":
        base.update(SMOKE_LOGGING)
    return replace(config_type(**base), **overrides)


# Every default that departs from the paper: {config type: {field: (paper's value, why)}}.
# A field missing here has the paper's value as its default.
DEPARTURES = {
    "ERLConfig": {
        "horizon": (None, "K = 2 x Appendix B.1.1's (HORIZON_FACTOR): with the paper's K the walkers stop at the "
                          "corner of the explored region furthest in phi from s0 (U-maze: the second corner)"),
        "boredom_norm": ("l2", "eq. (5) as written (l2 steps) collapses phi to a point with beta' = 2 and c = 30; "
                               "squared steps vanish with phi's scale and leave a finite equilibrium"),
        "boredom_scale": (1.0, "with squared steps summed over c steps, beta' = 2 outweighs eq. (4) about 100x "
                               "and keeps phi folded; beta' x 0.1 measured best"),
        "hi_reward_scale": (1.0, "eq. (3) is a few units at most against the entropy bonus 0.3 ln 8; at 1 pi_hi "
                                 "stays uniform"),
    },
    "LapRepConfig": {
        "beta": (1.0, "Wu et al.'s beta = 1 (w_neg): the penalty's minibatch-gradient noise grows with "
                      "beta and drowns the weak attractive signal; 0.05 measured best (see laprep.py)"),
    },
    "AlloConfig": {
        "barrier": (2.0, "the barrier's minibatch-gradient noise grows with b and drowns the pull of the mazes' "
                         "tiny eigen-gaps: d = 10, 6000 updates, b = 2 reached mean cosine 0.70 (4-rooms), 0.93 "
                         "(U-maze), 0.95 (T-maze); b = 0.5 0.955, 0.985, 0.988 (see allo.py)"),
        "anneal": (0.0, "a constant step size keeps the features jittering and lets close eigenvectors drift "
                        "out of order again (4-rooms, d = 10, seeds 0-2: mean cosine 0.96-0.97 at 5000 updates, "
                        "0.77-0.92 at 10,000); annealed over the second half of 6000 updates, 0.97-0.99"),
        "hidden": (256, "ALLO's network reads (x, y) through three 256-wide ReLU layers; ours is the paper's "
                        "Appendix B MLP on the one-hot state, as for Lap-rep and ERL, so the three compare on one "
                        "network"),
    },
}
SETTING_REASONS = {
    "num_updates": "training length of the budget (the paper: 700 epochs x 10 updates; BUDGET_UPDATES, "
                   "BUDGET_UPDATES_BY_MAZE; a layout file: at least LAYOUT_UPDATES_PER_STEP x its furthest "
                   "distance)",
    "num_snapshots": "snapshots saved for the figures (not a training setting)",
    "log_every": "logging interval (not a training setting)",
}
# The same, where a config type's reason differs: {config type: {field: why}}.
TYPE_SETTING_REASONS = {
    "AlloConfig": {"num_updates": "training length of the budget (the ALLO paper: 80,000 updates; "
                                  "ALLO_BUDGET_UPDATES)"},
}


def paper_config(cfg):
    """The paper's config for the same maze, prior and seed as ``cfg`` (Appendix B)."""
    if isinstance(cfg, MujocoERLConfig):
        return _paper_mujoco(cfg)
    paper = _package_default(cfg)
    values = {k: v for k, (v, _) in DEPARTURES[type(cfg).__name__].items() if v is not None}
    if isinstance(cfg, ERLConfig):
        values["horizon"] = _paper_maze_preset(cfg.env)["horizon"]
    return replace(paper, **values)


def _package_default(cfg):
    """The package's default config (paper budget) for ``cfg``'s maze, prior and seed."""
    preset = {AlloConfig: allo_preset, LapRepConfig: laprep_preset}.get(type(cfg), erl_preset)
    return preset(cfg.env, "paper", prior=cfg.prior, seed=cfg.seed)


def deviations(cfg) -> list[dict]:
    """Every field where ``cfg`` differs from the paper: [{field, paper, used, why}]."""
    paper, default = paper_config(cfg), _package_default(cfg)
    out = []
    for f in fields(cfg):
        used, ref = getattr(cfg, f.name), getattr(paper, f.name)
        if used != ref:
            known = DEPARTURES[type(cfg).__name__].get(f.name)
            if known is not None and used == getattr(default, f.name):
                why = known[1]
            elif isinstance(cfg, MujocoERLConfig) and cfg.num_walkers == MUJOCO_SMOKE["num_walkers"] \
                    and f.name in MUJOCO_SMOKE and used == MUJOCO_SMOKE[f.name]:
                why = MUJOCO_SMOKE_REASON
            elif isinstance(cfg, MujocoERLConfig) and f.name in MUJOCO_OPTION_REASONS:
                why = MUJOCO_OPTION_REASONS[f.name]
            elif isinstance(cfg, MujocoERLConfig) and f.name in MUJOCO_SETTING_REASONS \
                    and (f.name == "grid_spacing" or used == getattr(default, f.name)):
                why = MUJOCO_SETTING_REASONS[f.name]
            else:
                reasons = {**SETTING_REASONS, **TYPE_SETTING_REASONS.get(type(cfg).__name__, {})}
                why = reasons.get(f.name, "set by the caller (--set or an argument)")
            out.append({"field": f.name, "paper": ref, "used": used, "why": why})
    return out


# --- MuJoCo mazes (Section 4.2, Appendix B.2) -----------------------------------------------

MUJOCO_ENVS = ("pointmaze", "antmaze")


@dataclass(frozen=True)
class MujocoERLConfig(ERLConfig):
    """Algorithm 1 in a MuJoCo maze: the fields of :class:`ERLConfig` (defaults of Appendix B.2,
    the AntMaze) and what a continuous body adds: the inputs of the networks, the 5-value
    discretisation of each action dimension, the healthy range and the evaluation grid."""

    env: str = "antmaze"
    """pointmaze or antmaze"""
    p_reset: float = 0.2
    """probability that a walker is sent back to s0 before a batch of K steps"""
    p_rw: float = 0.3
    """probability that a batch is a random walk rather than skills"""
    horizon: int = 500
    """K: control steps per batch (the ant: 20 Hz, so 25 s of simulated time)"""
    skill_length: int = 100
    """c: control steps of one skill; L = ceil(K / c) skills per batch"""
    boredom_weight: float = 5.0
    """beta': weight of the boredom term eq. (5) in eq. (6)"""
    entropy_hi: float = 0.15
    """entropy coefficient of pi_hi"""
    num_updates: int = 10000
    """updates of Algorithm 1 (paper: 1000 epochs x 10 updates)"""
    log_every: int = 10
    """updates between two rows of the training history"""
    phi_input: str = "xy"
    """input of phi and pi_hi: xy (the position, Figure 6) or full (the position and the body's observation)"""
    low_input: str = "state"
    """input of pi_low besides delta: state (position and observation, as the gridworld's one-hot state) or
    proprio (the observation only, without the position)"""
    action_scale: float = 1.0
    """the 5 values of each action dimension span this fraction of the actuator's range (paper: 1)"""
    unhealthy: str = "ant-v5"
    """when the ant is reset to s0: ant-v5 (torso height outside Ant-v5's [0.2, 1.0] m, or upside down) or
    fallen (below 0.2 m or upside down: a hop above 1 m is not a fall)"""
    low_reward: str = "cosine"
    """pi_low's reward: cosine (eq. (2)) or scaled (progress along delta in units of the batch's mean step,
    :func:`erl_lite.agent.scaled_progress_rewards`)"""
    fall_penalty: float = 0.0
    """skill reward of the step on which the walker became unhealthy and was reset (eq. (2) has none)"""
    grid_spacing: float = 0.5
    """spacing (m) of the grid of positions phi is evaluated on (Figure 6)"""
    representation: str = "learned"
    """learned (Algorithm 1) or position: phi frozen at the true position (x, y) scaled to [-1, 1], a probe
    of whether pi_low can learn its skills when the representation is already right (d = 2)"""
    low_update: str = "a2c"
    """how pi_low learns from a batch: a2c (Algorithm 1, line 15: one A2C-MC step) or ppo (several clipped
    minibatch epochs with GAE advantages, :mod:`erl_lite.ppo`; pi_hi keeps its A2C-MC step)"""
    ppo_epochs: int = 10
    """low_update=ppo: passes over each batch"""
    ppo_minibatches: int = 32
    """low_update=ppo: minibatches per pass"""
    ppo_clip: float = 0.2
    """low_update=ppo: clip range of the probability ratio"""
    ppo_lr: float = 3e-4
    """low_update=ppo: Adam learning rate of pi_low and V_low"""
    low_gamma: float = 0.99
    """low_update=ppo: discount of the skill reward within a skill (A2C-MC: 1)"""
    gae_lambda: float = 0.95
    """low_update=ppo: lambda of GAE"""
    obs_norm: bool = False
    """pi_low reads its features normalised by their running mean and variance (:class:`erl_lite.agent.RunningNorm`)"""

    def __post_init__(self):
        super().__post_init__()
        check_choice(self, "env", MUJOCO_ENVS)
        check_choice(self, "phi_input", ("xy", "full"))
        check_choice(self, "low_input", ("state", "proprio"))
        check_choice(self, "unhealthy", ("ant-v5", "fallen"))
        check_choice(self, "low_reward", ("cosine", "scaled"))
        check_choice(self, "representation", ("learned", "position"))
        check_choice(self, "low_update", ("a2c", "ppo"))
        for name in ("ppo_epochs", "ppo_minibatches"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("ppo_clip", "ppo_lr"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("low_gamma", "gae_lambda"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.representation == "position" and self.dim != 2:
            raise ValueError(f"representation='position' needs dim=2, got dim={self.dim}")
        for name in ("grid_spacing", "action_scale", "fall_penalty"):
            check_non_negative(self, name)
        if self.grid_spacing == 0 or self.action_scale == 0:
            raise ValueError("grid_spacing and action_scale must be > 0")
        if self.action_scale > 1:
            raise ValueError(f"action_scale must be in (0, 1], got {self.action_scale}")


# Appendix B.2 (AntMaze); PointMaze is not in the paper: its K, c and grid are chosen for its
# geometry (1 m cells, 6 m from s0 to the far end, at most 5 cm per step): a skill of c = 20 steps
# goes at most one cell, K = 200 is about twice the steps a straight run to the far end takes
# (like the gridworlds' HORIZON_FACTOR), and random walks of K steps reach ~1 m (the first turn)
# AntMaze's departures (named in DEPARTURES, measured in the continuous-control chapter): under the
# random policy with the full torque range an ant is reset about 21 times per 1000 steps per ant
# (40 % of them hops above Ant-v5's 1 m, not falls); with half the range and only falls counted,
# 1.2 times; in 40-update ERL runs the resets fell from 19-20 to 1-2 per 1000 steps and the ants got
# 17.6 m along the corridor instead of 6.5 m (results/antmaze/departures).
MUJOCO_PRESETS = {
    "antmaze": dict(action_scale=0.5, unhealthy="fallen", low_update="ppo", obs_norm=True, entropy_low=0.0125),
    "pointmaze": dict(horizon=200, skill_length=20, grid_spacing=0.125),
}

DEPARTURES["MujocoERLConfig"] = {
    "boredom_norm": DEPARTURES["ERLConfig"]["boredom_norm"],
    "boredom_scale": (1.0, "as on the gridworlds (not re-tuned here); eq. (5) sums c squared steps, so at equal "
                           "step sizes beta' = 5 and c = 100 weigh it 500 times eq. (4)'s attraction (50 with 0.1)"),
    "hi_reward_scale": DEPARTURES["ERLConfig"]["hi_reward_scale"],
    "action_scale": (1.0, "AntMaze: with torques over the full range [-1, 1] random actions reset an ant ~21 times per "
                          "1000 steps (one in ~48 steps), so nearly every 100-step skill ends in a fall; over [-0.5, 0.5] "
                          "1.6 times"),
    "unhealthy": ("ant-v5", "AntMaze: Ant-v5's healthy range ends at 1 m, so a hop counts as a fall (40 % of the resets "
                            "under random actions); only falls (below 0.2 m, or upside down) reset the ant"),
}
MUJOCO_SETTING_REASONS = {
    "horizon": "PointMaze is not in the paper: K chosen for its geometry (MUJOCO_PRESETS)",
    "skill_length": "PointMaze is not in the paper: c chosen for its geometry (MUJOCO_PRESETS)",
    "grid_spacing": "the evaluation grid of Figure 6 (not a training setting)",
    "representation": "a probe, not Algorithm 1: phi frozen at the true position",
}
# Options for learning to walk (the continuous-control chapter): the reason, whenever one is set
MUJOCO_OPTION_REASONS = {
    "low_update": "a departure for the ant (erl_lite.ppo): one A2C step per batch of 16,000 steps left the skills' "
                  "cosine at 0.00 after 1,180 updates with phi exact; PPO reuses each batch for 320 minibatch steps",
    "obs_norm": "a departure for the ant: its velocities are ten times its angles; pi_low reads running-normalised "
                "features",
    "entropy_low": "0.1 on the sum of the 8 heads' entropies drove pi_low back towards uniform in the long run; "
                   "0.1 / 8 per head",
    **{name: "a setting of PPO for pi_low (low_update=ppo, erl_lite.ppo)"
       for name in ("ppo_epochs", "ppo_minibatches", "ppo_clip", "ppo_lr", "low_gamma", "gae_lambda")},
}
# AntMaze's third departure (MUJOCO_PRESETS), measured in the continuous-control chapter: with PPO for pi_low
# the skills' cosine went from 0.00 (A2C-MC, 1,180 updates, phi exact) to 0.4 in 250 updates, and the long run
# (results/antmaze/erl-ppo-s0) met the chapter's targets within 400 updates
DEPARTURES["MujocoERLConfig"].update({name: (paper, MUJOCO_OPTION_REASONS[name]) for name, paper in
                                      (("low_update", "a2c"), ("obs_norm", False), ("entropy_low", 0.1))})


def mujoco_preset(env: str = "antmaze", budget: str | None = None, **overrides) -> MujocoERLConfig:
    """Appendix B.2's config for ``env`` (``pointmaze``: :data:`MUJOCO_PRESETS`) at ``budget``, with ``overrides``."""
    budget = get_budget(budget)
    if env not in MUJOCO_PRESETS:
        raise ValueError(f"unknown MuJoCo maze {env!r}; known: {', '.join(MUJOCO_ENVS)}")
    updates = BUDGET_UPDATES_BY_MAZE[budget][env]
    # log every 10 updates, but at least 4 rows for a short run (the book's 8 AntMaze updates)
    base = dict(MUJOCO_PRESETS[env], env=env, num_updates=updates, log_every=min(10, max(1, updates // 4)))
    if budget == "smoke":
        base.update(MUJOCO_SMOKE)
    return replace(MujocoERLConfig(**base), **overrides)


def _paper_mujoco(cfg: MujocoERLConfig) -> MujocoERLConfig:
    paper = MujocoERLConfig(env=cfg.env, prior=cfg.prior, seed=cfg.seed)  # Appendix B.2
    return replace(paper, **{k: v for k, (v, _) in DEPARTURES["MujocoERLConfig"].items() if v is not None})


def deviations_table(cfg) -> str:
    """Every departure of ``cfg`` from the paper (:func:`deviations`) as a Markdown table."""
    rows = ["| field | paper | used | why |", "|---|---|---|---|"]
    for d in deviations(cfg):
        why = d["why"].replace("|", "/")
        rows.append(f"| `{d['field']}` | {d['paper']} | {d['used']} | {why} |")
    return "\n".join(rows)
