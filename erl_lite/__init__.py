"""erl_lite: Exploration-Driven Representation Learning (Erraqabi et al.) on a laptop CPU.

The public API, re-exported flat, is what a chapter needs::

    import erl_lite as erl
    erl.GridWorld.from_name("umaze")
    cfg = erl.erl_preset("pointmaze", "book")          # a config (any maze)
    result = erl.train(cfg)                             # Algorithm 1
    results = erl.train_seeds([erl.erl_preset("umaze", seed=s) for s in range(3)])  # gridworld seeds as one batch
    runs = erl.get_runs([erl.spec("erl", "umaze", seed=s) for s in range(3)])  # cached runs
    erl.figures.make("fig6", "book", "figs")            # a paper figure, PNG + JSON
"""
from .version import __version__  # noqa: F401

from .threads import limit_blas

limit_blas()  # one BLAS thread per process: runs go in parallel as processes (erl_lite.threads)

from . import experiments, figures, metrics, records, scoreboard  # noqa: E402
from .config import (BUDGETS, AlloConfig, ERLConfig, LapRepConfig, MujocoERLConfig, allo_preset,  # noqa: E402
                     deviations, deviations_table, erl_preset, get_budget, laprep_preset, parse_overrides,
                     replace)
from .domains import figure6_ranks  # noqa: E402
from .envs import (ENV_IDS, GridWorld, GridWorldEnv, NonUniformPrior, UniformPrior,  # noqa: E402
                   make_env, make_prior)
from .erl import load_networks, train  # noqa: E402
from .experiments import get_run, get_runs, spec, stored_run  # noqa: E402
from .losses import (allo_loss, boredom_loss, contrastive_loss, laplacian_loss,  # noqa: E402
                     representation_loss, safe_norm)
from .metrics import (CoverageTracker, dynamics_rank, eigenvector_cosines, laplacian_eigenvectors,  # noqa: E402
                      pairwise_rank, reach, region_eigenvectors, relative_change, span_balance, spearman,
                      spread, subspace_alignment, value_iteration, value_r2)
from .records import load_record, sweep_table  # noqa: E402
from .runs import RunStore, load_result  # noqa: E402
from .seeds_together import train_seeds  # noqa: E402

__all__ = [
    "experiments", "figures", "metrics", "records",
    "BUDGETS", "AlloConfig", "ERLConfig", "LapRepConfig", "MujocoERLConfig", "allo_preset", "deviations",
    "deviations_table", "erl_preset", "laprep_preset", "get_budget", "parse_overrides", "replace", "figure6_ranks",
    "ENV_IDS", "GridWorld", "GridWorldEnv", "NonUniformPrior", "UniformPrior", "make_env", "make_prior",
    "load_networks", "train", "train_seeds", "get_run", "get_runs", "spec", "stored_run",
    "allo_loss", "boredom_loss", "contrastive_loss", "laplacian_loss", "representation_loss", "safe_norm",
    "CoverageTracker", "dynamics_rank", "eigenvector_cosines", "laplacian_eigenvectors", "pairwise_rank", "reach",
    "region_eigenvectors", "relative_change", "span_balance", "spearman", "spread", "subspace_alignment",
    "value_iteration", "value_r2", "load_record", "sweep_table", "RunStore", "load_result",
]
