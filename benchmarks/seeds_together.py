"""Per-seed cost of an ERL update with S seeds trained together, against the single-seed trainer.

    python benchmarks/seeds_together.py [--env umaze] [--updates 200] [--seeds 1,3,5] [--rounds 3] [--out FILE.json]

Times ``erl_lite.erl.train`` on one seed and ``erl_lite.seeds_together.train_seeds`` on S
seeds (the book budget's config, ``num_updates`` = ``--updates``), in the same process,
interleaved over ``--rounds`` rounds after an untimed warm-up (the machine's speed drifts;
each ratio compares the medians of the same rounds), and prints milliseconds per update per seed and the ratio
batched / single (the target of issue 14: <= 0.5 at 3 seeds). Wall time of the whole
``train`` call, set-up and final metrics included, the same for both. Then the phases of
one batched update (``timings``), all seeds together. ``--out`` also writes these numbers, with
the machine, its load average and the date, to a JSON file (``results/scaling/seeds_together.json``).

    python benchmarks/seeds_together.py --compare [--env umaze] [--seeds 0,1,2]

trains the seeds at the book budget with both trainers instead and prints, per seed, how far
apart the two results are and the ERL metrics chapter 6 judges Figure 3 by (final dynamics
rank >= 0.9, reach >= 95% of the furthest BFS distance), with both trainers' wall times.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch

from erl_lite.config import erl_preset, parse_overrides, replace
from erl_lite.erl import train
from erl_lite.seeds_together import train_seeds


def compare(env: str, seeds: list[int]) -> None:
    """Both trainers on ``seeds`` at the book budget: distances and metrics per seed."""
    from erl_lite.envs.gridworld import GridWorld
    from erl_lite.metrics import dynamics_rank

    cfgs = [erl_preset(env, "book", seed=s) for s in seeds]
    grid = GridWorld.load(env)
    furthest = grid.distances(grid.start).max()
    t0 = time.perf_counter()
    single = [train(cfg, progress=False) for cfg in cfgs]
    t1 = time.perf_counter()
    together = train_seeds(cfgs, progress=False)
    t2 = time.perf_counter()
    print(f"{env}, book budget ({cfgs[0].num_updates} updates), seeds {seeds}: erl.train {t1 - t0:.0f} s "
          f"for all, train_seeds {t2 - t1:.0f} s (same machine, one after the other)")
    print("seed | trainer     | dynamics rank | pairwise rank | reach | coverage | fig3 targets met "
          "| max |phi - phi'| (centred) | first update the logged walkers differ")
    for s, a, b in zip(seeds, single, together):
        centre = lambda e: e - e.mean(0)  # noqa: E731
        gap = float(np.abs(centre(a["embedding"]) - centre(b["embedding"])).max())
        differ = next((r["update"] for r, q in zip(a["history"], b["history"])
                       if (r["reach"], r["coverage"]) != (q["reach"], q["coverage"])), None)
        for name, r in (("erl.train", a), ("train_seeds", b)):
            m = r["metrics"]
            rank = dynamics_rank(r["embedding"], grid)
            reach = m["reach"] / furthest
            print(f"{s:4d} | {name:11s} | {rank:13.3f} | {m['pairwise_rank']:13.3f} | {reach:5.0%} | "
                  f"{m['coverage']:8.0%} | {str(rank >= 0.9 and reach >= 0.95):16s} | "
                  + (f"{gap:.3g} | {differ}" if name == "train_seeds" else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="umaze")
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--seeds", default="1,3,5", help="batch sizes S to time")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override")
    parser.add_argument("--compare", action="store_true", help="both trainers at the book budget, per seed")
    parser.add_argument("--out", default=None, help="also write the timings to this JSON file")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.compare:
        compare(args.env, [int(s) for s in args.seeds.split(",")] if args.seeds != "1,3,5" else [0, 1, 2])
        return
    cfg = erl_preset(args.env, "book")
    cfg = replace(cfg, num_updates=args.updates, log_every=args.updates, **parse_overrides(cfg, args.set))
    sizes = [int(s) for s in args.seeds.split(",")]
    ms = {"single": []} | {S: [] for S in sizes}
    cpu = {"single": []} | {S: [] for S in sizes}
    phases = {S: {} for S in sizes}
    warm = replace(cfg, num_updates=5, log_every=5)  # the process's first calls pay its one-time costs: not timed
    train(warm, progress=False)
    train_seeds([replace(warm, seed=i) for i in range(max(sizes))], progress=False)
    for r in range(args.rounds):
        t0, c0 = time.perf_counter(), time.process_time()
        train(replace(cfg, seed=r), progress=False)
        ms["single"].append(1000 * (time.perf_counter() - t0) / args.updates)
        cpu["single"].append(1000 * (time.process_time() - c0) / args.updates)
        for S in sizes:
            t0, c0 = time.perf_counter(), time.process_time()
            train_seeds([replace(cfg, seed=r * 10 + i) for i in range(S)], progress=False, timings=phases[S])
            ms[S].append(1000 * (time.perf_counter() - t0) / args.updates / S)
            cpu[S].append(1000 * (time.process_time() - c0) / args.updates / S)
    single, single_cpu = float(np.median(ms["single"])), float(np.median(cpu["single"]))
    print(f"{args.env}: {args.updates} updates, N={cfg.num_walkers}, K={cfg.horizon}, hidden={cfg.hidden}, "
          f"torch threads=1, {args.rounds} rounds (median); wall time, and this process's CPU time")
    print(f"  single-seed trainer (erl.train):  {single:7.2f} ms per update (CPU {single_cpu:.2f})")
    for S in sizes:
        per, per_cpu = float(np.median(ms[S])), float(np.median(cpu[S]))
        print(f"  {S} seeds together (train_seeds): {per:7.2f} ms per update per seed (CPU {per_cpu:.2f})  -> "
              f"ratio {per / single:.2f} of the single-seed update (CPU {per_cpu / single_cpu:.2f})")
    total = args.rounds * args.updates
    for S in sizes:
        print(f"  phases at S={S}, all seeds together: " +
              ", ".join(f"{k} {1000 * v / total:.2f}" for k, v in phases[S].items()) + " ms per update")
    if args.out:
        rows = [dict(seeds=S, ms_per_update_per_seed=float(np.median(ms[S])),
                     cpu_ms_per_update_per_seed=float(np.median(cpu[S])),
                     ratio=float(np.median(ms[S])) / single, cpu_ratio=float(np.median(cpu[S])) / single_cpu,
                     rounds_ms=ms[S], phases_ms_per_update={k: 1000 * v / total for k, v in phases[S].items()})
                for S in sizes]
        meta = dict(machine=f"{platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, "
                            f"torch {torch.__version__}, 1 torch thread",
                    load_average=list(os.getloadavg()), date=time.strftime("%Y-%m-%d %H:%M %Z"),
                    command="python benchmarks/seeds_together.py " + " ".join(
                        f"--{k} {v}" for k, v in (("env", args.env), ("updates", args.updates),
                                                  ("seeds", args.seeds), ("rounds", args.rounds))),
                    config=dict(env=args.env, num_updates=args.updates, num_walkers=cfg.num_walkers,
                                horizon=cfg.horizon, hidden=cfg.hidden, overrides=args.set),
                    single=dict(ms_per_update=single, cpu_ms_per_update=single_cpu, rounds_ms=ms["single"]),
                    together=rows, target="issue 14: per seed, 3 seeds together <= 0.5 of a single-seed update")
        with open(args.out, "w") as f:
            json.dump(meta, f, indent=1)
        print(f"  written to {args.out}")


if __name__ == "__main__":
    main()
