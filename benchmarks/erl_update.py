"""Time one update of Algorithm 1, phase by phase, and the batched collector against a naive one.

    python benchmarks/erl_update.py [--env umaze] [--updates 200]

Runs the package's own trainer (``erl_lite.erl.train``) and prints milliseconds
per update for each phase: the policy tables (one forward of pi_hi and pi_low on
every input), the collection (numpy time loop over all walkers), the A2C step,
the representation step and logging; then the time of a naive collector
that loops over walkers and steps in Python with one policy forward per walker
per step, and the ratio.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from erl_lite.envs.gridworld import GridWorld
from erl_lite.agent import HierarchicalAgent
from erl_lite.config import erl_preset, parse_overrides, replace
from erl_lite.envs.priors import make_prior
from erl_lite.erl import train


def naive_collect(env, agent, starts, is_rw, c, L, rng):
    """Reference collector: a Python loop over walkers and steps, one forward per walker and step."""
    N, K = len(starts), c * L
    states = np.empty((N, K + 1), dtype=np.int64)
    for i in range(N):
        s = int(starts[i])
        states[i, 0] = s
        for t in range(K):
            with torch.no_grad():
                if t % c == 0:
                    p_hi = torch.softmax(agent.pi_hi(torch.tensor([s])), -1)[0].numpy()
                    delta = rng.choice(len(p_hi), p=p_hi / p_hi.sum())
                if is_rw[i]:
                    a = rng.integers(4)
                else:
                    x = agent.omega[[delta]]
                    p = torch.softmax(agent.pi_low(torch.tensor([s]), x), -1)[0].numpy()
                    a = rng.choice(4, p=p / p.sum())
            s = int(env.transitions[s, a])
            states[i, t + 1] = s
    return states


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="umaze")
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--naive-updates", type=int, default=3)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override")
    args = parser.parse_args()
    torch.set_num_threads(1)
    cfg = erl_preset(args.env, "book")
    cfg = replace(cfg, num_updates=args.updates, log_every=args.updates, **parse_overrides(cfg, args.set))
    c, L, N = cfg.skill_length, cfg.num_skills, cfg.num_walkers

    # --- the package's trainer, phase by phase
    timings = {}
    t0 = time.perf_counter()
    train(cfg, progress=False, timings=timings)
    wall = time.perf_counter() - t0
    per = {k: 1000 * v / args.updates for k, v in timings.items()}
    env = GridWorld.load(cfg.env)
    print(f"{args.env}: n_states={env.n_states}, N={N}, K={c * L} (L={L} x c={c}), torch threads=1")
    for k, v in per.items():
        print(f"  {k:15s} {v:7.2f} ms/update")
    total = sum(per.values())
    print(f"  {'total':15s} {total:7.2f} ms/update ({N * c * L * 1000 / total:.0f} env steps/s); "
          f"whole run with set-up and final metrics: {wall:.1f} s")

    # --- a naive collector with the same policies: a Python loop over walkers and steps
    rng, gen = np.random.default_rng(0), torch.Generator().manual_seed(0)
    agent = HierarchicalAgent(env.n_states, c, L, cfg.num_directions, cfg.hidden, generator=gen)
    prior = make_prior(cfg.prior, env, N, cfg.p_reset)
    states = prior.reset(rng)
    t0 = time.perf_counter()
    for _ in range(args.naive_updates):
        is_rw = rng.random(N) < cfg.p_rw
        naive_collect(env, agent, prior.next_batch(states, rng), is_rw, c, L, rng)
    naive = 1000 * (time.perf_counter() - t0) / args.naive_updates
    batched = per["tables"] + per["collect"]
    print(f"naive per-walker, per-step collector: {naive:8.1f} ms/update")
    print(f"batched collector (tables + collect): {batched:8.2f} ms/update  -> {naive / batched:.0f}x faster")


if __name__ == "__main__":
    main()
