"""Time the evaluation agents of Figures 4 and 5 trained together against one at a time.

    python benchmarks/eval_agents.py [--env umaze] [--batches 100] [--agents 1,5,10,25]

For each agent kind (``lfa``: Figure 4, ``control``: Figure 5) and each count A, trains A agents
(seeds 0..A-1, each on its own random representation, as the book's agents each have theirs) once
one at a time (:func:`erl_lite.evaluate.task.train_agent`, the naive way) and once together
(:func:`erl_lite.evaluate.task.train_agents`), checks that every curve is the same bit for bit,
and prints the wall time per agent of both and their ratio. Both in this process, one torch
thread, the same run: compare the ratios, not the times (these machines vary by 2x within an hour).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from erl_lite.envs.gridworld import GridWorld
from erl_lite.evaluate.protocol import make_agent, normalize
from erl_lite.evaluate.task import eval_preset, train_agent, train_agents


def agents_and_configs(kind: str, env: str, count: int, batches: int):
    """``count`` fresh agents of ``kind`` with their configs: seed a on a random [n, 2] representation."""
    n = GridWorld.load(env).n_states
    cfgs = [eval_preset(kind, env, "book", representation=f"random-{a}", seed=a, num_batches=batches)
            for a in range(count)]
    feats = [normalize(np.random.default_rng(1000 + a).normal(size=(n, 2))) for a in range(count)]
    return [make_agent(c, f) for c, f in zip(cfgs, feats)], cfgs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="umaze")
    parser.add_argument("--batches", type=int, default=100)
    parser.add_argument("--agents", default="1,5,10,25", help="comma-separated counts A")
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = GridWorld.load(args.env)
    print(f"{args.env}: {env.n_states} states, {args.batches} batches of 80 episodes, one torch thread")
    agents, cfgs = agents_and_configs("lfa", args.env, 2, 5)
    train_agents(agents, env, cfgs)  # warm up (first calls of torch's kernels)
    print(f"{'agent':8s} {'A':>3s} {'one at a time':>15s} {'together':>11s} {'ratio':>6s}  curves")
    for kind in ("lfa", "control"):
        for count in (int(a) for a in args.agents.split(",")):
            agents, cfgs = agents_and_configs(kind, args.env, count, args.batches)
            t0 = time.perf_counter()
            alone = [train_agent(a, env, c) for a, c in zip(agents, cfgs)]
            t_alone = (time.perf_counter() - t0) / count
            agents, cfgs = agents_and_configs(kind, args.env, count, args.batches)
            t0 = time.perf_counter()
            together = train_agents(agents, env, cfgs)
            t_together = (time.perf_counter() - t0) / count
            same = all(np.array_equal(x[k], y[k]) for x, y in zip(alone, together)
                       for k in ("return", "success", "steps", "value_loss", "entropy", "values"))
            print(f"{kind:8s} {count:3d} {t_alone:13.3f} s {t_together:9.3f} s {t_together / t_alone:6.2f}  "
                  f"{'bit for bit the same' if same else 'DIFFERENT'}")


if __name__ == "__main__":
    main()
