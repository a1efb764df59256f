"""Is Lap-rep converged at the book budget? The exact excess of its objective on its own data, over training.

    python benchmarks/laprep_convergence.py [--updates 40000] [--seeds 0] [--out results/laprep_convergence]

For each maze and for the settings of Figures 4 and 5 (non-uniform prior, d = 2 and d = 3) and
the uniform-prior reference (d = 2), one Lap-rep run of the book's preset trained for
``--updates`` updates, with a snapshot every 500. Each snapshot is scored against the run's own
data (:class:`erl_lite.data_laplacian.BufferObjective`): the span excess (0 = the span of a
minimiser of the loss Lap-rep's minibatches estimate, its finite buffer included), beside the
dynamics rank and the alignment with the full maze's eigenvectors, and the stopping rule
:func:`erl_lite.data_laplacian.converged_at` says from which update on the next 4,000 lower it
by less than 5 % (None: not within the run). Writes
``OUT/<maze>-<prior>-d<d>-s<seed>.json`` (the curves, the config, the machine and the wall time)
and prints the span excess at the book budget against the end of the run. A script, not a
test: it measures.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import erl_lite as erl
from erl_lite.provenance import machine
from erl_lite.data_laplacian import CONVERGENCE_TOL, CONVERGENCE_WINDOW, BufferObjective, converged_at
from erl_lite.laprep import train
from erl_lite.metrics import dynamics_rank

SETTINGS = (("nonuniform", 2), ("nonuniform", 3), ("uniform", 2))


def measure(env_name: str, prior: str, dim: int, seed: int, updates: int) -> dict:
    """One run's curves: updates [S], span_excess [S], dynamics_rank [S], alignment [S]."""
    env = erl.GridWorld.from_name(env_name)
    book = erl.laprep_preset(env_name, "book", prior=prior, dim=dim, seed=seed)
    cfg = erl.replace(book, num_updates=updates, num_snapshots=updates // 500, log_every=500)
    start = time.time()
    own = BufferObjective(cfg, env)
    minimum = own.minimum(dim)
    run = train(cfg, progress=False)
    rows = {int(h["update"]): h for h in run["history"]}
    snaps = run["snapshots"].astype(np.float64)
    excess = [own.span_excess(s) for s in snaps]
    return {"env": env_name, "prior": prior, "dim": dim, "seed": seed, "book_updates": book.num_updates,
            "updates": run["snapshot_updates"].tolist(),
            "span_excess": excess,
            "converged_at": converged_at(run["snapshot_updates"], excess),
            "rule": {"window": CONVERGENCE_WINDOW, "tol": CONVERGENCE_TOL},
            "dynamics_rank": [dynamics_rank(s, env) for s in snaps],
            "alignment": [rows[int(u)]["alignment"] for u in run["snapshot_updates"]],
            "minimum": minimum, "config": erl.config.to_dict(cfg), "machine": machine(),
            "command": f"python benchmarks/laprep_convergence.py --updates {updates} --seeds {seed}",
            "wall_s": time.time() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=40000)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--mazes", default="umaze,tmaze,fourrooms")
    parser.add_argument("--out", default="results/laprep_convergence")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for seed in (int(s) for s in args.seeds.split(",")):
        for env_name in args.mazes.split(","):
            for prior, dim in SETTINGS:
                r = measure(env_name, prior, dim, seed, args.updates)
                (out / f"{env_name}-{prior}-d{dim}-s{seed}.json").write_text(json.dumps(r, indent=1))
                at = {u: e for u, e in zip(r["updates"], r["span_excess"])}
                print(f"{env_name:9s} {prior:10s} d={dim} seed {seed}: span excess at {r['book_updates']} "
                      f"updates {at[r['book_updates']]:.3f}, at {args.updates} {r['span_excess'][-1]:.3f} "
                      f"(ratio {r['span_excess'][-1] / at[r['book_updates']]:.2f}); dynamics rank "
                      f"{r['dynamics_rank'][r['updates'].index(r['book_updates'])]:+.2f} -> "
                      f"{r['dynamics_rank'][-1]:+.2f}; converged at {r['converged_at']}; "
                      f"{r['wall_s']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
