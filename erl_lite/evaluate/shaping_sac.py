"""Reward shaping in the PointMaze and the AntMaze with soft actor-critic (Section 4.2.1, Appendix B.2.1; Figure 7).

The task of the gridworld part (:mod:`erl_lite.evaluate.shaping`) in the continuous
U: from s0, the centre of cell (1, 1), reach the disc of radius ``eps`` around the
goal at the far end, the centre of cell (3, 1): in the PointMaze (1 m cells) 6 m along
the corridor and 2 m in a straight line through the wall, in the AntMaze (4 m cells,
the paper's own panel) 24 m and 8 m. The rewards are those of
:class:`erl_lite.envs.rewards.PositionGoalReward` around
:class:`erl_lite.envs.pointmaze_env.PointMazeEnv` or
:class:`erl_lite.envs.antmaze_env.AntMazeEnv`: sparse, dense
``-||phi(s') - phi(g)||`` and mix, with phi = ours (the stored runs of Algorithm 1,
non-uniform prior), Lap-rep in both priors (:mod:`erl_lite.laprep_mujoco`), the raw
position (the L2 reward) and, not in the paper, the shortest-path distance to g inside
the U (an oracle that knows the walls).

The agent is stable-baselines3's SAC, configured, not subclassed, with Appendix
B.2.1's settings (gamma 0.99, temperature 0.1, tau 0.005, Adam 1e-4, episodes of
1000 steps, a replay buffer as large as the run) and its reward-scale search: for
every variant, ``search_scales`` on one seed, then the other seeds at the scale
whose success rate, averaged over the run's steps, was highest. The agent sees the
point's position and velocity, never phi, which is only in the reward. What we
change, to fit a CPU (:class:`SACConfig` says why, the shaping chapter shows the
measurements): far fewer steps, smaller networks, and a reduced set of scales at the
book budget; in the AntMaze, where one stored run of Algorithm 1 exists, every agent
seed shapes with that run's phi (and with Lap-rep's of the same seed), frozen at a
stated update (:data:`ANT_PHI`).

Each finished run is a JSON file (its config, its episodes, its wall time). The
book's runs are too long for a book build and are stored under
``results/<maze>/shaping/`` by ``python -m erl_lite shaping --env <maze>``, with their
provenance; other budgets go through the run store.
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import config as C
from ..runs import RunStore, write_json
from . import shaping

MAZES = ("pointmaze", "antmaze")
# variant -> (where phi comes from, reward kind). Sources: erl, laprep, laprep-uniform (learned, frozen),
# "position" (x, y in metres: the L2 reward), "geodesic" (the length of the shortest path to g inside the
# U: the oracle, not in the paper), None (sparse).
VARIANTS = {
    "erl-dense": ("erl", "dense"),
    "erl-mix": ("erl", "mix"),
    "laprep-dense": ("laprep", "dense"),
    "laprep-mix": ("laprep", "mix"),
    "laprep-uniform-dense": ("laprep-uniform", "dense"),
    "laprep-uniform-mix": ("laprep-uniform", "mix"),
    "l2": ("position", "dense"),
    "sparse": (None, "sparse"),
    "oracle": ("geodesic", "dense"),
}
FIGURE_VARIANTS = tuple(VARIANTS)
LABELS = {**{v: shaping.LABELS[v] for v in VARIANTS},
          "oracle": "oracle: -shortest-path distance to g (not in the paper)"}
LEARNED = {"erl": "nonuniform", "laprep": "nonuniform", "laprep-uniform": "uniform"}  # source -> prior
PAPER_SCALES = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 2.0)  # Appendix B.2.1's grid
EPISODE_KEYS = ("steps", "success", "goal_return", "return", "length", "progress", "end_x", "end_y")
EXTRA_KEYS = ("falls",)  # recorded per episode since the AntMaze runs (the PointMaze's stored runs lack it)


def maze_task(maze: str):
    """The task of ``maze``: PointMazeTask, or the AntMaze task of :class:`~erl_lite.envs.antmaze_env.AntMazeEnv`."""
    if maze == "antmaze":
        from ..envs.antmaze_env import FALLEN
        return FALLEN
    if maze == "pointmaze":
        from ..envs.pointmaze import PointMazeTask
        return PointMazeTask()
    raise ValueError(f"unknown maze {maze!r}; known: {', '.join(MAZES)}")


@dataclass(frozen=True)
class SACConfig:
    """One SAC agent on one reward of a continuous maze's goal task (stable-baselines3's SAC)."""

    maze: str = "pointmaze"
    """pointmaze or antmaze"""
    variant: str = "erl-dense"
    """reward variant (a key of VARIANTS)"""
    seed: int = 0
    """agent seed; it shapes with the representation of the same seed"""
    reward_scale: float = 1.0
    """SAC's reward scale: the factor on the whole reward (Appendix B.2.1 grid-searches it)"""
    representation: str = ""
    """where phi comes from: a stored run's directory or a run-store entry ('' for sparse, L2, oracle)"""
    # Departure: the paper trains 5e6 steps; SB3's SAC runs tens to a few hundred steps/s on one core of
    # this machine, by setting (benchmarks/sac_throughput.py), so the book's runs are 3e4 steps (SAC_BUDGETS).
    total_steps: int = 5_000_000
    """environment steps of training (the paper: 5e6)"""
    episode_length: int = 1000
    """T: steps per episode (Appendix B.2.1: 1000)"""
    eps: float = 0.25
    """success radius around g (m): the task's goal_radius (PointMaze 0.25, AntMaze 0.5)"""
    mix_weight: float = 0.5
    """dense part of the mix reward (the paper: 0.5)"""
    gamma: float = 0.99
    """discount (Appendix B.2.1)"""
    ent_coef: float = 0.1
    """SAC temperature alpha, fixed (Appendix B.2.1)"""
    tau: float = 0.005
    """soft target update (Appendix B.2.1)"""
    lr: float = 1e-4
    """Adam learning rate of actor and critics (Appendix B.2.1)"""
    buffer_size: int = 0
    """replay buffer; 0: the number of training steps (Appendix B.2.1)"""
    batch_size: int = 256
    """minibatch (not given in the paper; SB3's default)"""
    # The paper does not give the sizes; 256 x 256 is SB3's default. The book uses 64 x 64, which runs
    # 2.2x faster here (benchmarks/sac_throughput.py, one gradient step per env step).
    hidden: int = 256
    """width of the two hidden layers of actor and critics"""
    learning_starts: int = 100
    """uniformly random actions before the first update (SB3's default)"""
    # Departure: SB3's default (the paper does not say) is one gradient step per env step; the book takes
    # one per 4 steps, which runs 3.7x faster here (benchmarks/sac_throughput.py). Measured on the oracle
    # reward (scale 0.1, seed 0, 64 x 64): in its first 30,000 steps it reached g in 15 of 36 episodes
    # (28 of 45 between steps 18,000 and 48,000), where one step per env step reached g in none of 30
    # episodes in 30,000 steps (it had got 5 m along the corridor): 914 s, against 579 s for 60,000 steps
    # at one per 4 (both on this loaded machine).
    train_freq: int = 1
    """environment steps (per env) between two training phases"""
    gradient_steps: int = 1
    """gradient steps per training phase"""
    n_envs: int = 1
    """environments stepped together (DummyVecEnv)"""
    # Departure (AntMaze): with the full torque range SAC's first, nearly random actions flip the ant
    # about 8 times per 1000-step episode, each a walk back from s0; ERL's ants act with half the range
    # (MUJOCO_PRESETS["antmaze"]), where random actions fall 0.7 times per 1000 steps (AntMazeEnv).
    torque_scale: float = 1.0
    """AntMaze: the fraction of the torque range SAC's actions span (AntMazeEnv's action_scale)"""

    def __post_init__(self):
        C.check_choice(self, "maze", MAZES)
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}; known: {', '.join(VARIANTS)}")
        for name in ("total_steps", "episode_length", "batch_size", "hidden", "train_freq", "gradient_steps",
                     "n_envs", "learning_starts"):
            C.check_positive_int(self, name)
        for name in ("reward_scale", "eps", "ent_coef", "tau", "lr", "buffer_size"):
            C.check_non_negative(self, name)
        if not 0.0 < self.torque_scale <= 1.0:
            raise ValueError(f"torque_scale must be in (0, 1], got {self.torque_scale}")
        if not self.reward_scale > 0:
            raise ValueError(f"reward_scale must be > 0, got {self.reward_scale}")
        if not 0.0 <= self.gamma <= 1.0 or not 0.0 <= self.mix_weight <= 1.0:
            raise ValueError(f"gamma and mix_weight must be in [0, 1], got {self.gamma}, {self.mix_weight}")

    @property
    def name(self) -> str:
        """File name of the run: ``<variant>-rs<scale>-s<seed>``."""
        return f"{self.variant}-rs{self.reward_scale:g}-s{self.seed}"


@dataclass(frozen=True)
class ShapingSACConfig:
    """Figure 7's panel of a continuous maze: every variant, a reward-scale search on one seed, then every seed."""

    maze: str = "pointmaze"
    """pointmaze or antmaze (the agent's maze is set to it)"""
    variants: tuple = FIGURE_VARIANTS
    """reward variants (keys of VARIANTS)"""
    seeds: tuple = (0, 1, 2, 3, 4)
    """agent seeds (the paper: 5 runs)"""
    search_scales: tuple = PAPER_SCALES
    """reward scales tried on search_seed for every variant (Appendix B.2.1's grid)"""
    search_seed: int = 0
    """the seed of the reward-scale search (its runs at the chosen scale are reused)"""
    agent: SACConfig = field(default_factory=SACConfig)
    """the agents' settings (variant, seed, reward_scale and representation are set per run)"""
    representation_seed: int = -1
    """the seed of the representations every agent shapes with; -1: agent seed k uses representation seed k"""

    def __post_init__(self):
        C.check_choice(self, "maze", MAZES)
        if self.agent.maze != self.maze:
            object.__setattr__(self, "agent", C.replace(self.agent, maze=self.maze))
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown or not self.variants:
            raise ValueError(f"unknown variant(s) {unknown}; known: {', '.join(VARIANTS)}")
        if not self.seeds or self.search_seed not in self.seeds:
            raise ValueError(f"search_seed {self.search_seed} must be one of the seeds {self.seeds}")
        if not self.search_scales or min(self.search_scales) <= 0:
            raise ValueError(f"search_scales must be positive, got {self.search_scales}")
        object.__setattr__(self, "variants", tuple(self.variants))
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))
        object.__setattr__(self, "search_scales", tuple(float(s) for s in self.search_scales))


# The budgets, chosen by measurement (benchmarks/sac_throughput.py; SACConfig.train_freq): smoke runs
# every code path in seconds; book is 9 variants x (3 scales + 4 seeds) = 63 runs of 30,000 steps at
# about 100 steps/s each on a loaded 2-core machine, two at a time: about 2.5 hours, stored under
# results/pointmaze/shaping/ by `python -m erl_lite shaping`; paper is Appendix B.2.1.
# The AntMaze at the book budget, what one shared core does in about an hour (benchmarks/sac_throughput.py
# --ant: 540-700 env steps/s at one gradient step per 4 env steps, fastest with 8 envs and 2 gradient
# steps per vector step): 6 variants (Lap-rep's mix rewards left out) x (2 scales + 2 more seeds) = 24
# runs of 100,000 steps (the paper: 5e6), 3 seeds, the scales {0.1, 1} (1 was the paper's best for ours),
# half the torque range (SACConfig.torque_scale).
# Every agent seed shapes with the one stored phi of Algorithm 1 (ANT_PHI) and Lap-rep's seed 0.
ANT_VARIANTS = ("erl-dense", "erl-mix", "laprep-dense", "laprep-uniform-dense", "l2", "sparse")
ANT_BOOK_AGENT = dict(total_steps=100_000, hidden=64, n_envs=8, train_freq=1, gradient_steps=2, eps=0.5,
                      torque_scale=C.MUJOCO_PRESETS["antmaze"]["action_scale"])
ANT_BOOK_SEEDS = (0, 1, 2)
ANT_BOOK_SCALES = (0.1, 1.0)
SMOKE_AGENT = dict(total_steps=60, learning_starts=40, hidden=16, batch_size=16, episode_length=20)
SAC_BUDGETS = {"pointmaze": {
    "smoke": dict(agent=SMOKE_AGENT, seeds=(0, 1), search_scales=(1.0, 0.01)),
    "book": dict(agent=dict(total_steps=30_000, hidden=64, train_freq=4), seeds=(0, 1, 2, 3, 4),
                 search_scales=(1e-2, 1e-1, 1.0)),
    "paper": dict(agent=dict(), seeds=(0, 1, 2, 3, 4), search_scales=PAPER_SCALES),
}, "antmaze": {
    "smoke": dict(agent=dict(SMOKE_AGENT, eps=0.5, torque_scale=0.5), seeds=(0, 1), search_scales=(1.0, 0.01),
                  variants=ANT_VARIANTS, representation_seed=0),
    "book": dict(agent=ANT_BOOK_AGENT, seeds=ANT_BOOK_SEEDS, search_scales=ANT_BOOK_SCALES,
                 variants=ANT_VARIANTS, representation_seed=0),
    "paper": dict(agent=dict(eps=0.5, torque_scale=0.5), seeds=(0, 1, 2, 3, 4), search_scales=PAPER_SCALES,
                  representation_seed=0),
}}


def shaping_preset(budget: str | None = None, maze: str = "pointmaze", **overrides) -> ShapingSACConfig:
    """The shaping experiment of ``maze`` at ``budget`` (:data:`SAC_BUDGETS`), then ``overrides``
    (``agent=`` may be a dict of SACConfig fields)."""
    if maze not in MAZES:
        raise ValueError(f"unknown maze {maze!r}; known: {', '.join(MAZES)}")
    b = dict(SAC_BUDGETS[maze][C.get_budget(budget)])
    agent = overrides.pop("agent", {})
    if not isinstance(agent, SACConfig):
        agent = C.replace(SACConfig(maze=maze), **{**b.pop("agent"), **agent})
    else:
        b.pop("agent")
    return C.replace(ShapingSACConfig(maze=maze, agent=agent, **b), **overrides)


# --- phi: frozen functions of the position, picklable (they travel to worker processes) ------------
class MLPPhi:
    """A frozen phi network ``x -> tanh -> tanh -> d`` on ``xy / scale``, evaluated in numpy.

    The :class:`~erl_lite.networks.DenseMLP` of ERL's and Lap-rep's PointMaze phi (the tests check
    both agree), without torch in the reward's inner loop (a step's reward is one call).

    Args:
        state_dict: the DenseMLP's ``state_dict`` (``net.0``, ``net.2``, ``net.4`` weights and biases).
        scale: the divisor of the position (the map's half-width, as MujocoDomain.phi_features).
    """

    def __init__(self, state_dict: dict, scale: float):
        self.layers = [(np.asarray(state_dict[f"net.{i}.weight"], np.float64).T,
                        np.asarray(state_dict[f"net.{i}.bias"], np.float64)) for i in (0, 2, 4)]
        self.scale = float(scale)

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """[..., 2] positions (m) -> [..., d]."""
        (w1, b1), (w2, b2), (w3, b3) = self.layers
        h = np.tanh(np.asarray(xy, np.float64) / self.scale @ w1 + b1)
        return np.tanh(h @ w2 + b2) @ w3 + b3


class PositionPhi:
    """phi(xy) = xy (m): the L2 reward ``-||s' - g||``."""

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        return np.asarray(xy, np.float64)


class GeodesicPhi:
    """phi(xy) = [the length of the shortest path from xy to g inside the U] (m): the dense reward is minus
    the distance left to g around the walls, an oracle that knows them (not in the paper).

    The free space of the U is three rectangles around the inner wall block; a shortest path to g is
    straight if g is in sight, else it bends round the inner corners of the wall, the bottom-right one
    c1 and then the top-right one c2 (the geometry of :class:`~erl_lite.envs.pointmaze.PointMazeTask`:
    c1 = (0.5, -0.5), c2 = (0.5, 0.5)). The ball's radius is ignored.
    """

    def __init__(self, task=None, num_checks: int = 64):
        from ..envs.mujoco_maze import U_MAZE
        from ..envs.pointmaze import PointMazeTask

        task = PointMazeTask() if task is None else task
        geo, s = task.geometry, task.geometry.scaling
        if tuple(map(tuple, geo.maze_map)) != U_MAZE or tuple(task.goal_cell) != (3, 1):
            raise ValueError("GeodesicPhi knows the U of U_MAZE with the goal in cell (3, 1) only")
        self.goal = task.goal_xy
        self.c1 = geo.cell_rowcol_to_xy((2, 2)) + [s / 2, -s / 2]  # inner corners of the wall block of
        self.c2 = geo.cell_rowcol_to_xy((2, 2)) + [s / 2, s / 2]   # cells (2, 1) and (2, 2)
        self.wall_lo = geo.cell_rowcol_to_xy((2, 1)) - s / 2
        self.wall_hi = geo.cell_rowcol_to_xy((2, 2)) + s / 2
        self.t = np.linspace(0.0, 1.0, num_checks)

    def visible(self, a: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """[...] bool: the segment from ``a`` [2] to each point of ``xy`` [..., 2] misses the wall block
        (checked at ``num_checks`` points along it, the ends included)."""
        pts = a + self.t[:, None] * (xy[..., None, :] - a)  # [..., C, 2]
        inside = np.all((pts > self.wall_lo + 1e-9) & (pts < self.wall_hi - 1e-9), -1)
        return ~inside.any(-1)

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, np.float64)
        g, c1, c2 = self.goal, self.c1, self.c2
        via_c1 = np.linalg.norm(g - c1) + np.linalg.norm(xy - c1, axis=-1)
        via_c2 = np.linalg.norm(g - c1) + np.linalg.norm(c1 - c2) + np.linalg.norm(xy - c2, axis=-1)
        d = np.where(self.visible(g, xy), np.linalg.norm(xy - g, axis=-1),
                     np.where(self.visible(c1, xy), via_c1, via_c2))
        return d[..., None]


def phi_from_result(result: dict, maze: str = "pointmaze") -> MLPPhi:
    """The frozen phi of a run of ``maze`` (ERL's or Lap-rep's): its ``networks["phi"]``."""
    return MLPPhi(result["networks"]["phi"], maze_task(maze).geometry.x_center)


# --- the representations ---------------------------------------------------------------------------
def stored_dir(maze: str = "pointmaze") -> Path | None:
    """``results/<maze>/shaping`` of the checkout (the book's runs, made by ``python -m erl_lite shaping``),
    or None outside one."""
    from ..experiments import results_dir

    root = results_dir()
    return None if root is None else root / maze / "shaping"


# The AntMaze's phi: the paper-length run of Algorithm 1 goes on between sessions, so its phi is frozen
# at one update for Figure 7, a copy of its networks["phi"] then (made by pin_ant_phi).
ANT_PHI = dict(run="antmaze/erl-ppo-s0", update=1800, file="erl-ppo-s0-u1800-phi.npz")


def pin_ant_phi(run_dir: Path | None = None) -> Path:
    """Write ``results/antmaze/shaping/<ANT_PHI file>`` from the stored run's ``networks.pt``, which must be
    at update ``ANT_PHI["update"]`` (its history's last row); returns the file."""
    import torch

    from ..experiments import results_dir

    run_dir = Path(run_dir) if run_dir is not None else results_dir() / ANT_PHI["run"]
    last = json.loads((run_dir / "history.json").read_text())[-1]["update"]
    if last != ANT_PHI["update"]:
        raise ValueError(f"{run_dir} is at update {last}, not ANT_PHI's {ANT_PHI['update']}")
    phi = torch.load(run_dir / "networks.pt", weights_only=False)["phi"]
    path = stored_dir("antmaze") / ANT_PHI["file"]
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **{k: v.numpy() for k, v in phi.items()})
    return path


def _relative(path: Path) -> str:
    from ..experiments import results_dir

    root = results_dir()
    try:
        return "results/" + Path(path).resolve().relative_to(root.resolve()).as_posix()
    except (ValueError, AttributeError):
        return str(path)


def laprep_dir_name(prior: str, seed: int) -> str:
    return f"laprep-{prior}-s{seed}"


def get_laprep(prior: str, seed: int, budget: str, store: RunStore | None = None, out: Path | None = None,
               progress: bool = False, command: str | None = None, maze: str = "pointmaze") -> tuple[dict, str]:
    """Lap-rep's run in ``maze`` of ``prior`` and ``seed`` at ``budget``, and where it is from.

    In order: ``out`` (the CLI's directory; trained into it if absent, ``command`` in its config.json),
    then the stored ``results/<maze>/shaping/laprep-<prior>-s<seed>`` if its config is the budget's,
    else the run store (trained if absent).
    """
    import platform

    from ..laprep_mujoco import laprep_mujoco_preset, train
    from ..runs import load_result, save_result, source_fingerprint

    cfg = laprep_mujoco_preset(budget, prior=prior, seed=seed, env=maze)
    meta = {"method": "laprep", "env": maze, "budget": budget, "config": C.to_dict(cfg), "command": command,
            "machine": f"{platform.machine()}, {platform.system()}, python {platform.python_version()}, "
                       f"{os.cpu_count()} cores", "source": source_fingerprint()}
    for root in (out, stored_dir(maze)):
        path = None if root is None else Path(root) / laprep_dir_name(prior, seed)
        if path is not None and (path / "metrics.json").is_file():
            result = load_result(path)
            if C.same_run(result["config"]["config"], cfg):
                return result, _relative(path)
    if out is not None:
        path = Path(out) / laprep_dir_name(prior, seed)
        save_result(train(cfg, progress=progress), path, meta)
        return load_result(path), _relative(path)
    store = RunStore() if store is None else store
    path = store.get_or_run(cfg, lambda tmp: save_result(train(cfg, progress=progress), tmp, meta),
                            kind="laprep-mujoco")
    return load_result(path), f"run store: {path.name}"


def get_erl(seed: int, budget: str, store: RunStore | None = None, maze: str = "pointmaze") -> tuple[dict, str]:
    """Our run in ``maze`` of ``seed`` at ``budget`` (non-uniform prior), and where it is from.

    PointMaze: the stored ``results/pointmaze/erl-nonuniform-s<seed>`` if its config is the budget's, else
    the run store. AntMaze (seed 0 only, every budget): the phi of :data:`ANT_PHI`, as ``{"networks":
    {"phi": ...}}``; Algorithm 1 in the AntMaze takes days, so it is never trained here.
    """
    from ..experiments import get_run, make_config, stored_run

    if maze == "antmaze":
        path = stored_dir(maze)
        path = None if path is None else path / ANT_PHI["file"]
        if seed != 0 or path is None or not path.is_file():
            raise FileNotFoundError(f"the AntMaze phi of seed {seed} is not stored (only seed 0, "
                                    f"results/antmaze/shaping/{ANT_PHI['file']}, from erl_lite.evaluate."
                                    f"shaping_sac.pin_ant_phi)")
        with np.load(path) as z:
            phi = {k: z[k] for k in z.files}
        return {"networks": {"phi": phi}}, _relative(path)

    cfg = make_config("erl", maze, seed=seed, budget=budget)
    result = stored_run(f"{maze}/erl-nonuniform-s{seed}")
    if result is not None and "networks" in result and C.same_run(result["config"]["config"], cfg):
        return result, f"results/{maze}/erl-nonuniform-s{seed}"
    store = RunStore() if store is None else store
    return get_run("erl", maze, seed=seed, budget=budget, progress=False, store=store), \
        f"run store: {store.path(cfg, 'erl').name}"


def _laprep_worker(item):
    prior, seed, budget, out, command, maze = item
    get_laprep(prior, seed, budget, None, out, False, command, maze)
    return True


def representation_seeds(exp: ShapingSACConfig) -> dict:
    """{agent seed: the seed of the representations it shapes with}."""
    return {s: s if exp.representation_seed < 0 else exp.representation_seed for s in exp.seeds}


def get_representations(exp: ShapingSACConfig, budget: str, store: RunStore | None = None,
                        out: Path | None = None, progress: bool = False, command: str | None = None,
                        processes: int | None = None) -> tuple[dict, dict, dict]:
    """The phi of every (source, agent seed) the variants need (:func:`representation_seeds`).

    Returns:
        ({(source, seed): phi function}, {(source, seed): where it is from}, {(source, seed): the run's
        result dict}; learned sources only in the last).
    """
    phis, where, results = {}, {}, {}
    rep_seed = representation_seeds(exp)
    learned = sorted({VARIANTS[v][0] for v in exp.variants} & {"laprep", "laprep-uniform"})
    rep_seeds = sorted(set(rep_seed.values()))
    if out is not None and len(learned) * len(rep_seeds) > 1:  # the CLI: train the missing ones in parallel
        from ..experiments import run_parallel

        todo = [(LEARNED[src], seed, budget, out, command, exp.maze) for src in learned for seed in rep_seeds
                if not (Path(out) / laprep_dir_name(LEARNED[src], seed) / "metrics.json").is_file()]
        run_parallel(_laprep_worker, todo, processes, progress, desc=f"Lap-rep: {len(todo)} runs")
    for source in sorted({VARIANTS[v][0] for v in exp.variants} - {None}):
        for seed in exp.seeds:
            if source == "position":
                phis[source, seed], where[source, seed] = PositionPhi(), ""
                continue
            if source == "geodesic":
                phis[source, seed], where[source, seed] = GeodesicPhi(maze_task(exp.maze)), ""
                continue
            if source == "erl":
                result, w = get_erl(rep_seed[seed], budget, store, exp.maze)
            else:
                result, w = get_laprep(LEARNED[source], rep_seed[seed], budget, store, out, progress, command,
                                       exp.maze)
            phis[source, seed] = phi_from_result(result, exp.maze)
            where[source, seed], results[source, seed] = w, result
    return phis, where, results


# --- what a reward says before any agent learns on it (on a grid of positions) ---------------------
def grid_ascent(xy: np.ndarray, reward: np.ndarray, start: int, spacing: float) -> np.ndarray:
    """The grid points a walker visits moving, from point ``start``, to whichever of its 4 neighbours on
    the grid (``spacing`` m apart; a wall between two rows of the grid leaves them unconnected) has the
    highest ``reward``, as long as that is higher than where it stands: the continuous maze's
    :func:`erl_lite.evaluate.shaping.greedy_ascent`. It ends at the goal or at a local maximum.

    Args:
        xy: [M, 2] the grid (``MazeGeometry.grid``; with ``margin=0``, so that a path can turn round an
            inner corner of the wall); reward: [M] the reward of arriving at each point.
    Returns:
        [k] indices into xy, ``start`` first.
    """
    cell = np.floor(np.asarray(xy) / spacing + 1e-6).astype(int)  # each point's (column, row) on the grid
    key = {tuple(c): i for i, c in enumerate(cell)}
    path = [int(start)]
    while True:
        here = cell[path[-1]]
        nbrs = [key[c] for c in (tuple(here + d) for d in ((1, 0), (-1, 0), (0, 1), (0, -1))) if c in key]
        best = max(nbrs, key=lambda j: reward[j])
        if reward[best] <= reward[path[-1]]:
            return np.array(path)
        path.append(best)


def reward_promise(xy: np.ndarray, phi: np.ndarray, start_xy, goal_xy, distance: np.ndarray,
                   spacing: float) -> dict:
    """What the dense reward ``-||phi(s) - phi(g)||`` promises on a grid of positions, before any agent
    learns on it: Figure 7's exact measures in a continuous maze.

    Args:
        xy: [M, 2] grid positions (m), ``spacing`` m apart (a wall between two rows leaves them unconnected);
        phi: [M, d] the representation at those positions; ``phi(g)`` is its value at the grid point
            nearest ``goal_xy`` (as :func:`erl_lite.domains.figure6_ranks` does);
        start_xy, goal_xy: [2] s0 and g (m); distance: [M] the distance to g that knows the walls (m:
            the shortest path, or the corridor distance).
    Returns:
        dict: ``reward`` [M]; ``rho``, the Spearman correlation of the reward with ``-distance`` (1 when it
        orders the positions as the walls do); ``path``, the :func:`grid_ascent` from the grid point
        nearest s0; ``stop_m``, ``distance`` where that ascent stops (about 0 when it reaches g).
    """
    from ..metrics import spearman

    xy, phi, distance = np.asarray(xy), np.asarray(phi, np.float64), np.asarray(distance, np.float64)
    g = int(np.linalg.norm(xy - np.asarray(goal_xy), axis=1).argmin())
    start = int(np.linalg.norm(xy - np.asarray(start_xy), axis=1).argmin())
    reward = -np.linalg.norm(phi - phi[g], axis=1)
    path = grid_ascent(xy, reward, start, spacing)
    return dict(reward=reward, rho=float(spearman(reward, -distance)), path=path, stop_m=float(distance[path[-1]]))


def random_policy_success(num_walkers: int, steps: int, rng: np.random.Generator, eps: float = 0.25) -> np.ndarray:
    """[steps] the fraction of ``num_walkers`` points from s0, each force drawn uniformly in [-1, 1]^2 at
    every step (SB3's SAC before ``learning_starts``), that have been within ``eps`` of g by each step."""
    from ..envs.pointmaze import BatchedPoints

    points = BatchedPoints(num_walkers)
    reached = np.zeros(num_walkers, dtype=bool)
    out = np.empty(steps)
    for t in range(steps):
        points.step(rng.uniform(-1.0, 1.0, size=(num_walkers, 2)))
        reached |= np.linalg.norm(points.xy - points.task.goal_xy, axis=1) <= eps
        out[t] = reached.mean()
    points.close()
    return out


# --- one agent ------------------------------------------------------------------------------------
def make_env(cfg: SACConfig, phi=None):
    """The gymnasium env of ``cfg``: PointMazeEnv or AntMazeEnv, its PositionGoalReward, a TimeLimit of T steps."""
    from gymnasium.wrappers import TimeLimit

    from ..envs.rewards import PositionGoalReward

    if cfg.maze == "antmaze":
        from ..envs.antmaze_env import AntMazeEnv
        base = AntMazeEnv(action_scale=cfg.torque_scale)
    else:
        from ..envs.pointmaze_env import PointMazeEnv
        base = PointMazeEnv()
    _, kind = VARIANTS[cfg.variant]
    env = PositionGoalReward(base, base.task.goal_xy, kind, phi=phi, eps=cfg.eps, reward_scale=cfg.reward_scale,
                             weight=cfg.mix_weight)
    return TimeLimit(env, cfg.episode_length)


def episode_logger(gamma: float, maze: str = "pointmaze", report_every: int = 0, name: str = "",
                   episodes: dict | None = None):
    """An SB3 callback that records every finished episode: the step count at its end, success, the
    goal task's discounted return gamma^(t-1) (0 without success), the return of the agent's own
    reward, its length, how far along the corridor it got (m, the best of the episode), where it
    ended (end_x, end_y in m) and how often the ant fell and was put back at s0 (``falls``).
    ``report_every`` > 0: a line on stderr every that many episodes (steps, the last ones' success and progress).
    ``episodes``: the episodes of the run so far (a resumed run goes on from them)."""
    import sys

    from stable_baselines3.common.callbacks import BaseCallback

    corridor = maze_task(maze).corridor

    class EpisodeLogger(BaseCallback):
        def _on_training_start(self) -> None:
            n = self.training_env.num_envs
            self.episodes = ({k: list(v) for k, v in episodes.items()} if episodes is not None
                             else {k: [] for k in EPISODE_KEYS + EXTRA_KEYS})
            self.ret, self.length, self.best = np.zeros(n), np.zeros(n, dtype=int), np.zeros(n)
            self.falls = np.zeros(n, dtype=int)

        def _on_step(self) -> bool:
            infos, dones, rewards = self.locals["infos"], self.locals["dones"], self.locals["rewards"]
            for i, info in enumerate(infos):
                self.ret[i] += rewards[i]
                self.length[i] += 1
                self.best[i] = max(self.best[i], float(corridor.progress(info["xy"])))
                self.falls[i] += bool(info.get("fell", False))
                if dones[i]:
                    ok = bool(info.get("success", False))
                    e = self.episodes
                    e["steps"].append(int(self.num_timesteps))
                    e["success"].append(float(ok))
                    e["goal_return"].append(float(gamma ** (self.length[i] - 1)) if ok else 0.0)
                    e["return"].append(float(self.ret[i]))
                    e["length"].append(int(self.length[i]))
                    e["progress"].append(self.best[i])
                    e["end_x"].append(float(info["xy"][0]))
                    e["end_y"].append(float(info["xy"][1]))
                    e["falls"].append(int(self.falls[i]))
                    self.ret[i], self.length[i], self.best[i], self.falls[i] = 0.0, 0, 0.0, 0
                    n = len(e["steps"])
                    if report_every and n % report_every == 0:
                        print(f"{name}: {self.num_timesteps} steps, last {report_every} episodes: success "
                              f"{np.mean(e['success'][-report_every:]):.2f}, progress "
                              f"{np.mean(e['progress'][-report_every:]):.2f} m", file=sys.stderr, flush=True)
            return True

    return EpisodeLogger()


def make_sac(cfg: SACConfig, env):
    """stable-baselines3's SAC on ``env`` (an env or a VecEnv) with ``cfg``'s settings, on the CPU."""
    from stable_baselines3 import SAC

    return SAC("MlpPolicy", env, learning_rate=cfg.lr, buffer_size=cfg.buffer_size or cfg.total_steps,
               learning_starts=cfg.learning_starts, batch_size=cfg.batch_size, tau=cfg.tau, gamma=cfg.gamma,
               train_freq=cfg.train_freq, gradient_steps=cfg.gradient_steps, ent_coef=cfg.ent_coef,
               policy_kwargs=dict(net_arch=[cfg.hidden, cfg.hidden]), seed=cfg.seed, device="cpu")


CHECKPOINT_FILES = ("model.zip", "buffer.pkl", "state.json")
"""a checkpoint of one SAC run: SB3's model (networks and optimisers), its replay buffer, and the state
of the run (config, steps done, episodes so far, wall time, the steps it resumed at)"""


def checkpoint_saver(folder: Path, cfg: SACConfig, every: int, log, wall_before: float, resumed: list,
                     stop_after: int | None = None):
    """An SB3 callback that saves the run into ``folder`` every ``every`` steps (each file written beside
    and renamed into place, so a kill never leaves a half-written checkpoint) and, with ``stop_after``,
    stops the run once that many steps are done (leaving its checkpoint)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CheckpointSaver(BaseCallback):
        def _on_training_start(self) -> None:
            self.t0 = time.perf_counter()
            self.next_save = (self.num_timesteps // every + 1) * every

        def save(self) -> None:
            folder.mkdir(parents=True, exist_ok=True)
            self.model.save(folder / "model.tmp.zip")
            self.model.save_replay_buffer(folder / "buffer.tmp.pkl")
            write_json(folder / "state.tmp.json", dict(
                config=C.to_dict(cfg), num_timesteps=int(self.num_timesteps), episodes=log.episodes,
                wall_s=wall_before + time.perf_counter() - self.t0, resumed=resumed))
            for name in CHECKPOINT_FILES:
                stem, suffix = name.split(".")
                (folder / f"{stem}.tmp.{suffix}").replace(folder / name)

        def _on_step(self) -> bool:
            stop = stop_after is not None and self.num_timesteps >= stop_after
            if stop or self.num_timesteps >= self.next_save:
                self.save()
                self.next_save = (self.num_timesteps // every + 1) * every
            return not stop

    return CheckpointSaver()


def train_agent(cfg: SACConfig, phi=None, progress: bool = False, checkpoint: Path | None = None,
                checkpoint_every: int = 100_000, stop_after: int | None = None) -> dict:
    """Train SB3's SAC on ``cfg``'s reward; every finished episode and the wall time (``progress``: a line
    on stderr every 50 episodes).

    Args:
        checkpoint: a folder where the run saves itself every ``checkpoint_every`` steps
            (:data:`CHECKPOINT_FILES`, :func:`checkpoint_saver`) and from which it goes on when it holds a
            run of ``cfg``: a run stopped by the end of a session resumes from its last checkpoint. The
            folder is removed when the run is done. A resumed run is, up to its checkpoint, bit for bit the
            uninterrupted run; after it, not: the episodes in flight restart from s0 and the random streams
            start afresh (``resumed`` lists the steps it resumed at).
        stop_after: stop once this many steps are done, leaving the checkpoint (None: train to the end).
    Returns:
        dict: ``episodes`` ({key: list} for the keys of :data:`EPISODE_KEYS`), ``wall_s``,
        ``steps_per_s``, ``versions`` (of stable-baselines3 and torch), ``resumed`` (steps), and
        ``stopped_at`` (steps) when ``stop_after`` stopped it.
    """
    import shutil

    import stable_baselines3
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    venv = make_vec_env(lambda: make_env(cfg, phi), n_envs=cfg.n_envs, seed=cfg.seed)
    state = None
    if checkpoint is not None and all((Path(checkpoint) / f).is_file() for f in CHECKPOINT_FILES):
        state = json.loads((Path(checkpoint) / "state.json").read_text())
        if not C.same_run(state["config"], cfg):
            raise ValueError(f"{checkpoint} holds a checkpoint of another run; remove it to start this one")
    if state is None:
        model, episodes, wall_before, resumed, done = make_sac(cfg, venv), None, 0.0, [], 0
    else:
        model = SAC.load(Path(checkpoint) / "model.zip", env=venv, device="cpu")
        model.load_replay_buffer(Path(checkpoint) / "buffer.pkl")
        episodes, wall_before, done = state["episodes"], state["wall_s"], state["num_timesteps"]
        resumed = state["resumed"] + [done]
        if progress:
            print(f"{cfg.name}: resuming at {done} steps from {checkpoint}", file=sys.stderr, flush=True)
    log = episode_logger(cfg.gamma, cfg.maze, report_every=50 if progress else 0, name=cfg.name,
                         episodes=episodes)
    callbacks = [log]
    if checkpoint is not None or stop_after is not None:
        if checkpoint is None:
            raise ValueError("stop_after needs a checkpoint folder to stop into")
        callbacks.append(checkpoint_saver(Path(checkpoint), cfg, checkpoint_every, log, wall_before, resumed,
                                          stop_after))
    model.learn(cfg.total_steps - done, callback=CallbackList(callbacks), progress_bar=False,
                reset_num_timesteps=state is None)
    venv.close()
    wall = wall_before + time.perf_counter() - t0
    out = dict(episodes=log.episodes, wall_s=wall, steps_per_s=(model.num_timesteps - done) / (wall - wall_before),
               versions={"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
               resumed=resumed)
    if model.num_timesteps < cfg.total_steps:
        out["stopped_at"] = int(model.num_timesteps)
    elif checkpoint is not None:
        shutil.rmtree(checkpoint, ignore_errors=True)
    return out


def checkpoint_dir(cfg: SACConfig) -> Path:
    """Where a command-line run of ``cfg`` keeps its checkpoint while it trains (:func:`train_agent`): under
    the run store's root, outside the repository (a 10^6-step replay buffer is hundreds of MB), so a run
    stopped by the end of a session goes on from there in the next one on the same machine."""
    from ..runs import config_hash, default_root

    return default_root() / "sac-checkpoints" / f"{cfg.maze}-{cfg.name}-{config_hash(cfg)}"


def run_file(root: Path, cfg: SACConfig) -> Path:
    return Path(root) / "sac" / f"{cfg.name}.json"


def get_agent(cfg: SACConfig, phi=None, store: RunStore | None = None, out: Path | None = None) -> dict:
    """The run of ``cfg``: from ``out`` or the stored directory if there with this config, else trained
    (into ``out`` when given, else into the run store). The dict of :func:`train_agent` plus ``config``."""
    for root in (out, stored_dir(cfg.maze)):
        if root is not None and run_file(root, cfg).is_file():
            data = json.loads(run_file(root, cfg).read_text())
            if C.same_run(data["config"], cfg):
                return data
    if out is not None:
        from ..provenance import machine

        started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        data = dict(train_agent(cfg, phi, progress=True, checkpoint=checkpoint_dir(cfg)), config=C.to_dict(cfg),
                    started_utc=started, machine=machine())
        run_file(out, cfg).parent.mkdir(parents=True, exist_ok=True)
        write_json(run_file(out, cfg), data)
        return data
    store = RunStore() if store is None else store

    def run(tmp: Path):
        write_json(tmp / "run.json", dict(train_agent(cfg, phi), config=C.to_dict(cfg)))

    return json.loads((store.get_or_run(cfg, run, kind="sac-shaping") / "run.json").read_text())


def _agent_worker(item):
    cfg, phi, root, out = item
    get_agent(cfg, phi, RunStore(root), out)
    return True


def run_agents(cfgs: list, phis: dict, store: RunStore, out: Path | None, processes: int | None,
               progress: bool, desc: str) -> list[dict]:
    """The runs of ``cfgs`` in order; the missing ones are trained ``processes`` at a time."""
    from ..experiments import run_parallel

    def phi_of(c):
        source = VARIANTS[c.variant][0]
        return None if source is None else phis[source, c.seed]

    def have(c):
        return any(root is not None and run_file(root, c).is_file()
                   and C.same_run(json.loads(run_file(root, c).read_text())["config"], c)
                   for root in (out, stored_dir(c.maze))) or (out is None and store.has(c, kind="sac-shaping"))

    missing = [(c, phi_of(c), store.root, out) for c in cfgs if not have(c)]
    run_parallel(_agent_worker, missing, processes, progress, desc=f"{desc}: {len(missing)} SAC runs")
    return [get_agent(c, phi_of(c), store, out) for c in cfgs]


# --- the experiment -------------------------------------------------------------------------------
def agent_config(exp: ShapingSACConfig, variant: str, seed: int, scale: float, where: dict) -> SACConfig:
    source = VARIANTS[variant][0]
    return C.replace(exp.agent, variant=variant, seed=seed, reward_scale=float(scale),
                     representation=where.get((source, seed), ""))


def search_score(run: dict, total_steps: int, num_points: int = 200) -> tuple[float, float]:
    """What the reward-scale search ranks a run by: (success rate, progress along the corridor), each
    averaged over the run's environment steps (the per-episode values interpolated at ``num_points``
    equally spaced step counts): the highest success, then the furthest progress (when none succeeds)."""
    e = run["episodes"]
    if not e["steps"]:
        return 0.0, 0.0
    x = np.linspace(0, total_steps, num_points)
    return (float(np.interp(x, e["steps"], e["success"]).mean()), float(np.interp(x, e["steps"], e["progress"]).mean()))


def best_scales(exp: ShapingSACConfig, search: dict) -> dict:
    """{variant: the scale of search_scales with the highest :func:`search_score`} (the first of equals)."""
    out = {}
    for v in exp.variants:
        scores = [search_score(search[v, s], exp.agent.total_steps) for s in exp.search_scales]
        out[v] = exp.search_scales[max(range(len(scores)), key=lambda i: scores[i])]
    return out


def curves(exp: ShapingSACConfig, runs: dict) -> dict:
    """The runs as the gridworld trainer's result (:func:`erl_lite.evaluate.shaping.train_shaping`), so
    that its curve and verdict functions apply: agent a is variant ``variants[a // num_seeds]``, seed
    ``seeds[a]``; per episode, [A, max episodes] arrays padded with NaN."""
    keys = [(v, s) for v in exp.variants for s in exp.seeds]
    width = max(len(runs[k]["episodes"]["steps"]) for k in keys)
    out = {}
    for key in EPISODE_KEYS:
        arr = np.full((len(keys), max(width, 1)), np.nan)
        for a, k in enumerate(keys):
            y = runs[k]["episodes"][key]
            arr[a, :len(y)] = y
        out[key] = arr
    out.update(variants=list(exp.variants), seeds=np.array([s for _, s in keys]))
    return out


def final_summary(result: dict, fraction: float = 0.1) -> dict:
    """Per variant of a :func:`get_sac_shaping` result, each seed's last ``fraction`` of episodes:
    {variant: dict(scale, success [S] (rate), whole [S] (success over the whole run), progress [S] (m along
    the corridor, the best point of each episode, averaged), episodes [S] (in the whole run), falls [S]
    (falls per episode, NaN where the runs did not record them))}, seeds in ``config.seeds`` order."""
    out = {}
    for v in result["variants"]:
        last = [max(1, int(round(fraction * len(result["runs"][v, s]["episodes"]["steps"]))))
                for s in result["config"].seeds]
        falls = [np.mean(result["runs"][v, s]["episodes"]["falls"][-k:]) if "falls" in result["runs"][v, s]["episodes"]
                 else np.nan for s, k in zip(result["config"].seeds, last)]
        out[v] = dict(scale=result["scales"][v],
                      success=np.array([y.mean() for y in shaping.final_values(result, v, "success", fraction)]),
                      whole=np.array([y.mean() for y in shaping.final_values(result, v, "success", 1.0)]),
                      progress=np.array([y.mean() for y in shaping.final_values(result, v, "progress", fraction)]),
                      episodes=np.array([len(y) for y in shaping.final_values(result, v, "success", 1.0)]),
                      falls=np.array(falls))
    return out


def get_sac_shaping(budget: str | None = None, maze: str = "pointmaze", processes: int | None = None,
                    progress: bool = True, store: RunStore | None = None, out: str | Path | None = None,
                    search_only: bool = False, command: str | None = None, **overrides) -> dict:
    """Figure 7's runs in ``maze`` at ``budget``: the reward-scale search, then every seed at the best scale.

    Runs are read from ``out`` (the CLI's directory) or the stored ``results/<maze>/shaping/`` when
    their config is this budget's, else trained (into ``out``, or the run store), ``processes`` at a time.
    ``search_only``: stop after the search (returns ``config``, ``scales``, ``search``, ``search_runs``).

    Returns:
        :func:`curves`'s dict plus ``config`` (the :class:`ShapingSACConfig`), ``scales`` ({variant:
        chosen scale}), ``search`` ({(variant, scale): (success, progress) of :func:`search_score`}),
        ``runs`` ({(variant, seed): run dict}), ``search_runs``, ``representations`` ({(source, seed):
        where}), ``representation_results``, ``wall_s`` (the runs' summed training time).
    """
    budget = C.get_budget(budget)
    store = RunStore() if store is None else store
    out = None if out is None else Path(out)
    if processes is None and budget == "smoke":
        processes = 1  # smoke runs take a second; a worker process takes seconds to import torch
    exp = shaping_preset(budget, maze, **overrides)
    phis, where, rep_results = get_representations(exp, budget, store, out, progress, command, processes)

    # --- the reward-scale search on one seed, every variant
    search_cfgs = {(v, s): agent_config(exp, v, exp.search_seed, s, where) for v in exp.variants
                   for s in exp.search_scales}
    search = dict(zip(search_cfgs, run_agents(list(search_cfgs.values()), phis, store, out, processes, progress,
                                               "reward-scale search")))
    scales = best_scales(exp, search)
    scores = {k: search_score(r, exp.agent.total_steps) for k, r in search.items()}
    if search_only:
        return dict(config=exp, scales=scales, search=scores, search_runs=search, representations=where)

    # --- every seed at its variant's scale
    run_cfgs = {(v, s): agent_config(exp, v, s, scales[v], where) for v in exp.variants for s in exp.seeds}
    todo = {k: c for k, c in run_cfgs.items() if k[1] != exp.search_seed}
    runs = dict(zip(todo, run_agents(list(todo.values()), phis, store, out, processes, progress, "seeds")))
    runs.update({(v, exp.search_seed): search[v, scales[v]] for v in exp.variants})
    result = curves(exp, runs)
    result.update(config=exp, scales=scales, runs=runs, search_runs=search, representations=where,
                  representation_results=rep_results,
                  search=scores,
                  wall_s=float(sum(r["wall_s"] for r in {**search, **runs}.values())))
    return result




# --- the CLI: `python -m erl_lite shaping --env pointmaze --budget book --out results/pointmaze/shaping` --
def run_cli(budget: str | None, out: str | Path, processes: int | None, search_only: bool, command: str,
            maze: str = "pointmaze", **overrides) -> dict:
    """Train every missing run of the budget into ``out`` (resumable: finished runs are kept, and a run
    stopped mid-way goes on from its last checkpoint on the same machine, :func:`checkpoint_dir`), appending
    a segment to ``out/provenance.json``: command, git commit, machine, start, wall time, status, the runs
    it trained."""
    from datetime import datetime, timezone

    from ..provenance import git_commit, machine

    budget = C.get_budget(budget)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    prov_path = out / "provenance.json"
    segments = json.loads(prov_path.read_text())["segments"] if prov_path.is_file() else []
    before = {p.relative_to(out).as_posix() for p in out.rglob("*.json")}
    commit, dirty = git_commit()
    segment = dict(command=command, maze=maze, budget=budget, git_commit=commit, uncommitted_package_changes=dirty,
                   machine=machine(), processes=processes,
                   started_utc=datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"), status="running")
    t0 = time.perf_counter()

    def write(status: str) -> None:
        made = sorted({p.relative_to(out).as_posix() for p in out.rglob("*.json")} - before - {"provenance.json"})
        segment.update(status=status, wall_s=time.perf_counter() - t0, trained=made)
        write_json(prov_path, dict(segments=[*segments, segment], continue_with=command,
                                   note="run continue_with from the repository root to train what is missing "
                                        "(finished runs are kept; a run stopped mid-way resumes from its "
                                        "checkpoint where this machine kept it, else it starts again)"))

    write("running")
    try:
        result = get_sac_shaping(budget, maze, processes, True, None, out, search_only, command, **overrides)
    except BaseException as err:
        write(f"stopped: {type(err).__name__}")
        raise
    write("finished")
    return result
