"""Train (or load from the run store) the runs behind the ERL targets and print their metrics.

    python benchmarks/erl_targets.py [--budget book] [--seeds 0 1 2] [--layout FILE ...]

For each maze and seed: the default Algorithm 1 run and the beta' = 0 ablation
(non-uniform prior), and Lap-rep (d = 2) in both priors. The metrics are computed
here from the saved embeddings and exact BFS distances / Laplacian eigenvectors,
not read from the runs' own logs. Runs train two at a time (``$ERL_PROCESSES``).
"""
from __future__ import annotations

import argparse

import numpy as np

from erl_lite.envs.gridworld import GridWorld
from erl_lite import metrics
from erl_lite.experiments import get_runs, spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", default="book")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--mazes", nargs="+", default=["umaze", "tmaze", "fourrooms"])
    parser.add_argument("--layout", nargs="*", default=[], help="extra layout files (ERL default only)")
    parser.add_argument("--no-baselines", action="store_true", help="skip the ablation and Lap-rep runs")
    args = parser.parse_args()

    rows = []  # (label, env name, spec)
    for maze in args.mazes:
        for s in args.seeds:
            rows.append(("erl", maze, spec("erl", maze, seed=s, budget=args.budget)))
            if not args.no_baselines:
                rows.append(("erl beta'=0", maze, spec("erl", maze, seed=s, budget=args.budget, boredom_weight=0.0)))
                for prior in ("uniform", "nonuniform"):
                    rows.append((f"laprep {prior}", maze, spec("laprep", maze, prior, s, args.budget)))
    for path in args.layout:
        for s in args.seeds:
            rows.append(("erl", path, spec("erl", path, seed=s, budget=args.budget)))
    results = get_runs([r[2] for r in rows])

    print(f"{'method':20s} {'maze':28s} {'seed':>4s} {'rank':>6s} {'pairs':>6s} {'align':>6s} {'wall_s':>7s}")
    table = {}
    for (label, maze, s), res in zip(rows, results):
        env = GridWorld.load(maze)
        emb = res["embedding"]
        basis = metrics.laplacian_eigenvectors(env, emb.shape[1])[1]
        vals = (metrics.dynamics_rank(emb, env), metrics.pairwise_rank(emb, env),
                metrics.subspace_alignment(emb, basis))
        table.setdefault((label, maze), []).append(vals)
        print(f"{label:20s} {maze[-28:]:28s} {s['seed']:4d} {vals[0]:6.3f} {vals[1]:6.3f} {vals[2]:6.3f} "
              f"{res['metrics']['wall_s']:7.1f}")
    print("\nmean (min) over seeds")
    for (label, maze), vals in table.items():
        v = np.array(vals)
        print(f"{label:20s} {maze[-28:]:28s} rank {v[:, 0].mean():.3f} ({v[:, 0].min():.3f})  "
              f"pairs {v[:, 1].mean():.3f} ({v[:, 1].min():.3f})  align {v[:, 2].mean():.3f}")


if __name__ == "__main__":
    main()
